"""The running block: a mission or a teleoperated step on a TaskForce engine, ticked while it
runs, journaled so a crashed flight rebuilds it from ``mission.procedure``/``mission.params``
and the journal, and carries on."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flight.app import FlightApp
from flight.compute import ComputeMeter
from flight.downlink import Downlink
from flight.estop import EStop
from flight.mission_time import MissionTime
from flight.procedures import ProcedureLibrary
from flight.recording import FlightRecorder
from flight.robot.interface import RobotInterface
from flight.task_library.memory import StepMemory
from flight.task_library.services import Services
from flight.taskforce import REGISTRY, Block, Engine, build
from flight.taskforce.block import DefinitionError
from flight.teleop_steps import TeleopStep
from shared.clock import Clock
from shared.delivery import PRIORITY_REPORT
from shared.operator_vocabulary import AUTONOMY_LEVELS, AutonomyLevel
from shared.protocol import Event

__all__ = ["JOURNAL", "Runner"]

log = logging.getLogger("flight.runner")
JOURNAL = "taskforce.jsonl"  # the running block's journal, in the run folder


class Runner:
    """Owns the engine of the running block (None before the first) and what it runs (``mode``)."""

    def __init__(self, app: FlightApp, robot: RobotInterface, clock: Clock, run_dir: Path, services: Services,
                 procedures: ProcedureLibrary, downlink: Downlink, estop: EStop, time: MissionTime,
                 compute: ComputeMeter, recorder: FlightRecorder, steps: dict[str, TeleopStep],
                 on_start: Callable[[float], Any] | None) -> None:
        self.app, self.robot, self.clock, self.services, self.procedures = app, robot, clock, services, procedures
        self.downlink, self.estop, self.time, self.compute, self.recorder = downlink, estop, time, compute, recorder
        self.journal = Path(run_dir) / JOURNAL
        self.steps = steps  # the teleoperation steps, by name
        self._on_start = on_start
        self.engine: Engine | None = None
        self.mode = ""  # "mission" or "step:<name>"

    def check_idle(self, args: dict[str, Any]) -> str | None:
        """Why a command that starts a block is refused now (None: it is not)."""
        if self.engine is not None and not self.engine.finished:
            return f"{self.mode or 'a block'} is still running (abort it first)"
        level = args.get("autonomy")
        if level is not None and level not in AUTONOMY_LEVELS:
            return f"autonomy must be one of {', '.join(AUTONOMY_LEVELS)}, not {level!r}"
        return None

    def run_mission(self, name: str, params: dict[str, Any], autonomy: str) -> None:
        root = build(self.procedures.spec(name), name, self.procedures.registry, params)
        self._start(root, "mission", autonomy)
        with self.app.store.transaction():  # a restarted flight rebuilds the same mission
            self.app.store.put("mission.procedure", name)
            self.app.store.put("mission.params", params)
            self.time.clear()
        if self._on_start is not None:
            self._on_start(self.clock.now())

    def run_step(self, name: str, slot: str) -> None:
        root = build(self.steps[name].spec(name), name, REGISTRY, {"slot": slot})
        self._start(root, f"step:{name}", AutonomyLevel.HIGH.label)
        if self._on_start is not None:
            self._on_start(self.clock.now())

    def _start(self, root: Block, mode: str, autonomy: str) -> None:
        self.journal.unlink(missing_ok=True)
        self.time.hold()
        # a mission learns afresh; teleoperated steps of one task go on from what the last one learned
        carried = self.engine.memory if self.engine is not None and mode.startswith("step:") else None
        memory = carried if isinstance(carried, StepMemory) else StepMemory()
        self.engine = Engine(root, self.clock, journal=self.journal, autonomy=autonomy, services=self.services,
                             memory=memory)
        started_at = self.clock.now()
        self.time.restart()
        self.mode = mode
        self.downlink.attach(self.engine, mode, started_at)
        self.engine.start()

    def restore(self, default: str) -> None:
        """After a crash: rebuild the mission from its journal and carry on (or ask, for an
        interrupted Task that is not safe to repeat). ``default``: the mission of an older store."""
        if not self.journal.exists():
            return
        params = self.app.store.get("mission.params") or {}
        name = self.app.store.get("mission.procedure") or default
        self.time.restore()
        try:
            root = build(self.procedures.spec(name), name, self.procedures.registry, params)
        except (KeyError, DefinitionError) as exc:  # the procedure is gone or no longer builds
            log.error("cannot restore mission %s: %s", name, exc)
            return
        try:
            engine = Engine.restore(root, self.clock, self.journal, services=self.services, memory=StepMemory())
        except Exception as exc:  # a journal from another block, or unreadable: say so, start clean
            log.error("cannot restore from %s: %s", self.journal, exc)
            return
        self.engine, self.mode = engine, "mission"
        self.downlink.attach(engine, self.mode)
        self.app.send_down(Event(root.path, "restored", self.clock.now(), {"state": engine.root.state.name}),
                           PRIORITY_REPORT)
        for req in engine.pending_help():  # raised while replaying, before the hooks were on
            self.downlink.on_help(req)
        fault = self.robot.fault_state()
        if fault.estop and not engine.finished:  # stopped while e-stopped: ask again
            self.estop.trip(engine, fault.faults, self.mode)
        log.info("restored %s from %s: %s", root.path, self.journal, engine.root.state.name)

    def busy(self) -> bool:
        return self.engine is not None and self.engine.busy()

    def tick(self) -> bool:
        """One engine tick and ``tick_dt`` of robot time if anything runs; False when idle."""
        engine = self.engine
        if engine is None or not engine.busy() or self.estop.pending is not None:
            if engine is not None and engine.finished:
                self.downlink.final(self.estop.reason)  # an operator's abort ends a block between ticks
            elif engine is not None:
                self.time.waiting()
            self.downlink.flush(force=True)
            self.time.idle()
            return False
        fault = self.robot.fault_state()
        if fault.estop and not engine.finished:
            self.estop.trip(engine, fault.faults, self.mode)
            return False
        self.time.hold()
        self.time.waited()
        with self.compute.measure():
            engine.tick()
        # the world goes on while the robot thinks: its computing is mission time too
        self.robot.advance(self.services.tick_dt + self.compute.take_owed())
        self.services.perception.poll()
        self.recorder.robot_state(self.robot.joint_state(), wrench=self.robot.wrist_wrench)
        if engine.finished:
            self.downlink.final(self.estop.reason)
        self.downlink.flush()
        return True

    def close(self) -> None:
        if self.engine is not None and self.engine.journal is not None:
            self.engine.journal.sync()
