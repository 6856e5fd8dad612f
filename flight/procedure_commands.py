"""The commands of procedures as data: ``library`` (the manifest down), ``procedure`` (one
uplinked, checked and kept) and one command per kept procedure, its params as the command's
arguments, checked against their declarations before it starts (docs/contracts.md,
"Procedures as data")."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from flight.app import FlightApp
from flight.dispatcher import Rejected
from flight.procedures import ProcedureLibrary, ProcedureRefused
from shared.clock import Clock
from shared.delivery import PRIORITY_BULK, PRIORITY_REPORT
from shared.operator_vocabulary import AutonomyLevel
from shared.params import Param
from shared.protocol import Command, Event

__all__ = ["ProcedureCommands", "check_params", "command_args"]

ANY_ARG = (str, int, float, bool, list, dict)  # what an argument for an ``any`` parameter may be
Check = Callable[[dict[str, Any]], str | None]
Run = Callable[[str, dict[str, Any], str], None]  # (mission, params, autonomy level)


def check_params(name: str, declared: dict[str, Param], args: dict[str, Any]) -> str | None:
    """Why a command's arguments do not fit the Block ``name``'s declared params, or None."""
    for key, value in args.items():
        if key == "autonomy":
            continue
        if key not in declared:
            return f"{name} has no parameter {key!r} (known: {', '.join(declared) or 'none'})"
        try:
            declared[key].check(value)
        except ValueError as exc:
            return str(exc)
    missing = [p.name for p in declared.values() if p.required and p.default is None and p.name not in args]
    return f"{name} needs {', '.join(missing)}" if missing else None


def command_args(declared: dict[str, Param]) -> dict[str, Any]:
    """The command's argument types: the Block's params and the autonomy level."""
    return {**{p.name: ANY_ARG if p.type is object else p.type for p in declared.values()}, "autonomy": str}


class ProcedureCommands:
    """Puts the procedure commands on ``app``'s dispatcher; ``check_idle`` refuses a command
    while a block runs, ``run`` starts a mission by name."""

    def __init__(self, library: ProcedureLibrary, app: FlightApp, clock: Clock, check_idle: Check, run: Run) -> None:
        self.library, self.app, self.clock = library, app, clock
        self._check_idle, self._run = check_idle, run

    def register(self) -> None:
        d = self.app.dispatcher
        d.register("library", self._library)
        d.register("procedure", self._upload, args={"name": str, "data": bytes}, required=("name", "data"),
                   check=self._check_idle)
        for name in self.library.uplinked():
            self._register(name)

    def _library(self, command: Command, app: FlightApp) -> None:
        app.send_down(Event("", "library", self.clock.now(), {"manifest": self.library.manifest().encode(),
                                                               "missions": self.library.names()}), PRIORITY_BULK)

    def _upload(self, command: Command, app: FlightApp) -> None:
        name = command.args["name"]
        taken = set(app.dispatcher.names()) - set(self.library.uplinked())
        try:
            spec = self.library.upload(name, command.args["data"], taken)
        except ProcedureRefused as exc:
            raise Rejected("bad_args", f"procedure {name} refused: {exc}") from None
        self._register(name)  # its arguments are the new version's params
        app.send_down(Event("", "procedure", self.clock.now(), {"name": name, "params": [p.name for p in spec.params]}),
                      PRIORITY_REPORT)

    def _params(self, name: str) -> dict[str, Param]:
        return {p.name: p for p in self.library.spec(name).params}

    def _register(self, name: str) -> None:
        """Procedure ``name`` runs as command ``name``."""
        def check(args: dict[str, Any]) -> str | None:
            return self._check_idle(args) or check_params(name, self._params(name), args)

        def run(command: Command, app: FlightApp) -> None:
            given = {k: v for k, v in command.args.items() if k != "autonomy"}
            self._run(name, given, command.args.get("autonomy", AutonomyLevel.HIGH.label))

        self.app.dispatcher.register(name, run, args=command_args(self._params(name)), check=check, replace=True)
