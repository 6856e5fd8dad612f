"""A finished trial's world replayed in-process, to see why it failed and whether a change fixes it.

``scenarios replay TRIAL_DIR`` rebuilds the trial from its folder (its ``world.json``, the faults
the sim host played, its seed, mission and params from ``summary.json``) and runs the flight's
autonomy and the simulator in one process on one manual clock, with no link, no ground and no
operator: the first help request ends the replay and is printed. A mission with a setup command
(stow-ctb: remove-ctb first, so the robot holds a bag) runs it first, as a trial does. Each step
of the mission is printed as it ends (``depth`` 2 prints the steps' parts too: a transfer's
unstow steps), with what it reported and where the bag truly is, so a failure reads as a
story. It is a debugging aid, not a trial: the robot's thinking moves when each motion starts,
so a replay need not take the path the trial took, and it is never judged.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.dispatcher import Rejected
from flight.robot.sim.fault_catalogue import fault_kind
from flight.robot.sim.world_spec import world_from_dict
from flight.simhost import SimHost
from flight.taskforce.events import ElementEvent
from scenarios.mission import SETUP
from scenarios.mission_params import draw_params
from scenarios.offline_link import offline_endpoint
from shared.clock import ManualClock
from shared.errors import FieldError
from shared.protocol import Command

__all__ = ["REPLAYABLE", "Replay", "ReplayError", "replay_trial", "trial_inputs"]

REPLAYABLE = ("remove-ctb", "transfer-ctb", "inspect-rack", "stow-ctb")
_ENDINGS = ("succeeded", "failed", "done")


def _run(auto: Autonomy, host: SimHost, clock: ManualClock, max_s: float) -> str | None:
    """Tick the running engine and the world until the block ends; why it stopped before, if it did."""
    while not auto.engine.finished:
        if clock.now() >= max_s:
            return f"the replay's limit of {max_s:g} mission s"
        if not auto.tick():
            return "help: " + "; ".join(h.reason for h in auto.engine.pending_help())
        host.tick()
    return None


class ReplayError(ValueError):
    """A trial folder that cannot be replayed; the message names the file and why."""


@dataclass(frozen=True)
class Replay:
    """What one replay ended with."""

    outcome: str | None  # the mission's outcome, or None: stopped by help, the time limit or a failed setup
    stopped: str | None  # why it ended before the mission did
    mission_s: float
    wall_s: float
    truth: dict[str, Any]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise ReplayError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise ReplayError(f"{path}: not valid JSON: {exc}") from None


def trial_inputs(trial: Path) -> tuple[str, dict[str, Any], int, list[dict[str, Any]], dict[str, Any], list[str]]:
    """The trial's mission, params, seed, the faults the sim host plays, its world, and the
    faults left out (the link's and the runner's: a replay has neither)."""
    summary = _read_json(trial / "summary.json")
    if not isinstance(summary, dict) or summary.get("mission") not in REPLAYABLE:
        raise ReplayError(f"{trial / 'summary.json'}: mission: must be one of {', '.join(REPLAYABLE)}, "
                          f"got {summary.get('mission') if isinstance(summary, dict) else summary!r}")
    world = _read_json(trial / "world.json")
    planned = _read_json(trial / "faults.json") if (trial / "faults.json").exists() else []
    if not isinstance(planned, list) or not all(isinstance(f, dict) and "name" in f for f in planned):
        raise ReplayError(f"{trial / 'faults.json'}: must be a list of {{name, params}}")
    kept, left_out = [], []
    for fault in planned:
        try:
            by_sim_host = fault_kind(str(fault["name"])).applies.by_sim_host
        except ValueError as exc:
            raise ReplayError(f"{trial / 'faults.json'}: {exc}") from None
        (kept if by_sim_host else left_out).append(fault)
    params = summary.get("params") or {}
    if not isinstance(params, dict):
        raise ReplayError(f"{trial / 'summary.json'}: params: must be a mapping, got {params!r}")
    return (summary["mission"], params, int(summary.get("seed") or 0), kept, world,
            [str(f["name"]) for f in left_out])


def replay_trial(trial: Path, out: Path, *, max_s: float = 400.0, depth: int = 1,
                 say: Callable[[str], None] = print) -> Replay:
    """Run the trial's mission (after its setup command, if it has one) again in-process in its
    world, into the fresh folder ``out``, printing the end of each element ``depth`` levels under
    the mission (1: the mission's own steps, ``remove_ctb.press_buckle``)."""
    mission, params, seed, faults, world_data, left_out = trial_inputs(trial)
    try:
        world = world_from_dict(world_data)
        commands = [Command(mission, dict(params))]
        if mission in SETUP:  # its task file's params, drawn from the world as the trial drew them
            name, given = SETUP[mission]
            commands.insert(0, Command(name, draw_params(given, name, world_data, seed)))
    except FieldError as exc:
        raise ReplayError(f"{trial / 'world.json'}: {exc}") from None
    if out.exists() and any(out.iterdir()):
        raise ReplayError(f"{out}: not empty (a replay writes a fresh flight store and world state)")
    out.mkdir(parents=True, exist_ok=True)
    if left_out:
        say(f"left out (no link or runner here): {', '.join(left_out)}")
    clock = ManualClock()
    app = FlightApp(offline_endpoint(out, clock), clock, {})
    host = SimHost(out, clock, seed=seed, faults=faults, world=world)
    auto = Autonomy(app, host.robot, clock, out, "replay", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    start = host.oracle.object_pose("ctb").position.copy()

    def step_ended(event: ElementEvent) -> None:
        if 1 <= event.source.count(".") <= depth and event.name in _ENDINGS:
            moved = np.round(host.oracle.object_pose("ctb").position - start, 3).tolist()
            say(f"{clock.now():7.1f} s  {event.source} {event.name}  {str(event.payload)[:160]}  bag moved {moved}")

    wall0, stopped, outcome = time.monotonic(), None, None
    try:
        for command in commands:
            if len(commands) > 1:
                say(f"{clock.now():7.1f} s  {command.name} {command.args}")
            try:
                app.dispatcher.resolve(command)(command, app)  # the mission's engine is made by its command
            except Rejected as exc:
                raise ReplayError(f"{trial / 'summary.json'}: the flight refused {command.name} {command.args}: "
                                  f"{exc}") from None
            auto.engine.on_event(step_ended)
            stopped = _run(auto, host, clock, max_s)
            outcome = auto.engine.outcome if auto.engine.finished else None
            if stopped is None and command is not commands[-1] and outcome != "succeeded":
                stopped, outcome = f"the setup ({command.name}) ended {outcome}", None
            if stopped is not None:
                break
        return Replay(outcome, stopped, clock.now(), time.monotonic() - wall0, host.truth())
    finally:
        auto.close()
        host.close()
