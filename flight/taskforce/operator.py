"""The operator's commands, as the flight app receives them from the link, applied to an engine.

A command is a small dict: ``{"op": "pause", "path": "remove_ctb.affordance"}``,
``{"op": "respond", "help_id": "h1", "response": "adjust", "data": {"dz": 0.01}}``,
``{"op": "confirm", "id": 3}``, ``{"op": "autonomy", "level": "low"}``. :func:`apply` checks it
and answers ``{"ok": True}`` or ``{"ok": False, "error": "..."}``; a refused command changes nothing.
"""

from __future__ import annotations

from typing import Any

from flight.taskforce.engine import Engine, OperatorError
from shared.operator_vocabulary import TASK_RESPONSES, AutonomyLevel

__all__ = ["apply", "OPS"]

OPS = ("start", "pause", "resume", "abort", "retry", "skip", "respond", "confirm", "autonomy")


def _need(cmd: dict[str, Any], key: str, typ: type) -> Any:
    if key not in cmd:
        raise OperatorError(f"{cmd.get('op')}: missing {key!r}")
    v = cmd[key]
    if not isinstance(v, typ) or isinstance(v, bool) and typ is int:
        raise OperatorError(f"{cmd.get('op')}: {key!r} must be {typ.__name__}")
    return v


def apply(engine: Engine, cmd: dict[str, Any]) -> dict[str, Any]:
    """Apply one operator command; never raises for bad input."""
    try:
        if not isinstance(cmd, dict):
            raise OperatorError("a command is a mapping with an 'op'")
        op = cmd.get("op")
        data = cmd.get("data") or {}
        if not isinstance(data, dict):
            raise OperatorError("'data' must be a mapping")
        if op == "start":
            engine.start(**data)
        elif op in ("pause", "resume", "abort", "skip"):
            getattr(engine, op)(_need(cmd, "path", str))
        elif op == "retry":
            engine.retry(_need(cmd, "path", str), data=data)
        elif op == "respond":
            response = _need(cmd, "response", str)
            if response not in TASK_RESPONSES:
                raise OperatorError(f"respond: {response!r} is not one of {', '.join(TASK_RESPONSES)}")
            engine.respond(_need(cmd, "help_id", str), response, data)
        elif op == "confirm":
            engine.confirm(_need(cmd, "id", int))
        elif op == "autonomy":
            try:
                level = AutonomyLevel.parse(cmd.get("level"))
            except ValueError as exc:
                raise OperatorError(str(exc)) from None
            engine.set_autonomy(level)
        else:
            raise OperatorError(f"unknown operator command {op!r} (known: {', '.join(OPS)})")
    except OperatorError as exc:
        return {"ok": False, "error": str(exc)}
    return {"ok": True}
