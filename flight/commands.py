"""The flight's command catalogue on the dispatcher: the built-in missions (:data:`MISSIONS`),
the teleoperation steps (``step``: the runner's, from ``flight/task_library/teleop_steps.yaml``), the
procedures' commands (:mod:`flight.procedure_commands`), ``tree`` and ``snapshot``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flight.app import FlightApp
from flight.dispatcher import Rejected
from flight.downlink import Downlink
from flight.procedure_commands import ProcedureCommands, check_params, command_args
from flight.robot.interface import Pose, RobotInterface
from flight.runner import Runner
from flight.task_library import INSPECT_FILE, MISSION_FILE, STOW_FILE, TRANSFER_FILE
from flight.taskforce.report import snapshot_of
from flight.teleop_steps import DEFAULT_SLOT
from shared.clock import Clock
from shared.delivery import PRIORITY_BULK
from shared.operator_vocabulary import AutonomyLevel
from shared.protocol import Command

__all__ = ["BUILTIN_MISSION", "MISSIONS", "MissionCommand", "builtin_missions", "register_commands"]


@dataclass(frozen=True)
class MissionCommand:
    """A built-in mission run by one command: its Block's params (the bag's ``slot``, ...) and an
    ``autonomy`` level as the command's arguments."""

    block: str  # the mission's Block in the procedure library
    file: Path  # its Block file
    slots: tuple[str, ...] = ()  # its params that name a slot of the map, each a different one


MISSIONS: dict[str, MissionCommand] = {
    "remove-ctb": MissionCommand("remove_ctb", MISSION_FILE, ("slot",)),
    "inspect-rack": MissionCommand("inspect_rack", INSPECT_FILE),
    "stow-ctb": MissionCommand("stow_ctb", STOW_FILE, ("slot",)),
    "transfer-ctb": MissionCommand("transfer_ctb", TRANSFER_FILE, ("from", "to")),
}
BUILTIN_MISSION = MISSIONS["remove-ctb"].block  # what a store of an older flight was running


def builtin_missions() -> dict[str, Path]:
    """The procedure library's built-in Blocks: name -> file."""
    return {m.block: m.file for m in MISSIONS.values()}


def register_commands(app: FlightApp, runner: Runner, downlink: Downlink, robot: RobotInterface,
                      slots: dict[str, Pose], clock: Clock) -> None:
    """Every command of the catalogue on ``app``'s dispatcher."""
    d = app.dispatcher

    def check_slot(args: dict[str, Any]) -> str | None:
        slot = args.get("slot", DEFAULT_SLOT)
        if slot not in slots:
            return f"no slot {slot!r} in the map; slots: {', '.join(sorted(slots))}"
        return None

    def check_slots(entry: MissionCommand, declared: dict[str, Any], args: dict[str, Any]) -> str | None:
        """The mission's slot params name slots of the map, each a different one."""
        named = {k: args.get(k, declared[k].default) for k in entry.slots}
        for key, slot in named.items():
            if slot not in slots:
                return f"{key}: no slot {slot!r} in the map; slots: {', '.join(sorted(slots))}"
        if len(set(named.values())) < len(named):
            return f"{' and '.join(named)} name the same slot ({next(iter(named.values()))}): they must differ"
        return None

    def check_step(args: dict[str, Any]) -> str | None:
        if args["name"] not in runner.steps:
            return f"no step {args['name']!r}; known: {', '.join(runner.steps)}"
        return None

    def mission(entry: MissionCommand, declared: dict[str, Any]) -> Any:
        block = entry.block
        defaults = {k: declared[k].default for k in entry.slots}  # the slots it works on, named in its journal

        def run(command: Command, app: FlightApp) -> None:
            given = {k: v for k, v in command.args.items() if k != "autonomy"}
            runner.run_mission(block, {**defaults, **given}, command.args.get("autonomy", AutonomyLevel.HIGH.label))
        return run

    def tree(command: Command, app: FlightApp) -> None:
        if runner.engine is None:
            raise Rejected("unsupported", "nothing has run yet")
        app.send_down(snapshot_of(runner.engine), PRIORITY_BULK)

    for name, entry in MISSIONS.items():
        declared = {p.name: p for p in runner.procedures.spec(entry.block).params}
        d.register(name, mission(entry, declared), args=command_args(declared),
                   check=lambda a, n=name, e=entry, dec=declared: runner.check_idle(a) or check_params(n, dec, a)
                   or check_slots(e, dec, a))
    ProcedureCommands(runner.procedures, app, clock, runner.check_idle, runner.run_mission).register()
    d.register("tree", tree)
    d.register("snapshot", lambda c, a: downlink.send_snapshot(c.args.get("camera", "head_left")),
               args={"camera": str}, check=lambda a: None if a.get("camera", "head_left") in robot.camera_names()
               else f"no camera {a.get('camera')!r}")
    d.register("step", lambda c, a: runner.run_step(c.args["name"], c.args.get("slot", DEFAULT_SLOT)),
               args={"name": str, "slot": str}, required=("name",),
               check=lambda a: runner.check_idle(a) or check_slot(a) or check_step(a))
