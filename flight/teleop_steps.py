"""The teleoperation baseline's steps (``step NAME``), read from ``flight/task_library/teleop_steps.yaml``:
each one element of the flight's library with its params, run as a Block of its own. The file is
checked whole when it is read (every element known, every step builds); a bad one names the
file, the field and why."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flight.task_library import TELEOP_STEPS_FILE
from flight.taskforce import REGISTRY, BlockSpec, DefinitionError, Registry, build
from shared.errors import FileFieldError, read_yaml
from shared.params import Param

__all__ = ["DEFAULT_SLOT", "TeleopStep", "TeleopStepsError", "load_teleop_steps"]

DEFAULT_SLOT = "lower-middle"  # a step without a slot: the paper's bag, as remove-ctb's


class TeleopStepsError(FileFieldError):
    """A teleoperation step file that does not load: its file, field and why."""


@dataclass(frozen=True)
class TeleopStep:
    """One step: the library element it runs and that element's params."""

    element: str
    params: Mapping[str, Any]

    def spec(self, name: str) -> BlockSpec:
        """Step ``name`` as a Block: it starts the element, and ends as the element does."""
        spec = BlockSpec(f"teleop_{name}", params=(Param("slot", str, DEFAULT_SLOT),)).add(
            "step", self.element, **self.params)
        ok = "succeeded" if self.element.endswith("_step") else "done"
        return (spec.connect("self.start", "step.start").connect(f"step.{ok}", "self.succeeded")
                .connect("step.failed", "self.failed"))


def load_teleop_steps(path: Path = TELEOP_STEPS_FILE, registry: Registry = REGISTRY) -> dict[str, TeleopStep]:
    """Step name -> step, in the file's order; :class:`TeleopStepsError` if any entry is wrong."""
    source = str(path)
    doc = read_yaml(path, TeleopStepsError)
    steps = doc.get("steps") if isinstance(doc, dict) else None
    if not isinstance(steps, dict) or not steps:
        raise TeleopStepsError(source, "steps", "must be a mapping of step name -> {type, params}")
    out: dict[str, TeleopStep] = {}
    for name, entry in steps.items():
        where = f"steps.{name}"
        if not isinstance(entry, dict) or set(entry) - {"type", "params"}:
            raise TeleopStepsError(source, where, "must be a mapping with type and params (nothing else)")
        element, params = entry.get("type"), entry.get("params", {})
        if not isinstance(element, str) or element not in registry.names():
            raise TeleopStepsError(source, f"{where}.type", f"{element!r} is not an element of the flight's library")
        if not isinstance(params, dict):
            raise TeleopStepsError(source, f"{where}.params", "must be a mapping")
        step = TeleopStep(element, params)
        try:
            build(step.spec(str(name)), str(name), registry, {"slot": DEFAULT_SLOT})
        except DefinitionError as exc:
            raise TeleopStepsError(source, f"{where}.params", exc.message) from None
        out[str(name)] = step
    return out
