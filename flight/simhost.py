"""The simulation host: the world the flight process lives in during scenarios.

It builds the MuJoCo world the trial drew (a :class:`WorldSpec`) with the harness's faults, hands the autonomy nothing but the
:class:`MujocoRobot` (the robot interface), and on the harness's side of the fence writes the
world oracle's truth to ``truth.json`` for the judge. It also keeps the world's physical state
on disk after every turn in which physics ran, because the world of a real robot does not
vanish when its flight software crashes: a restarted flight process finds the arm, the strap
and the bag where they were, the hands gripping and the e-stop latched as the robot's own
controller kept them, and the world goes on for the time the flight was down (up to
:data:`MAX_CATCH_UP_S`) with the robot holding where it stopped."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from flight.control.outcome import Outcome, Reason
from flight.geometry import tilt_deg
from flight.perception.dictionary import load_dictionary
from flight.planning.motion import MotionPlanner, Plan
from flight.robot.sim.fault_catalogue import Applies, FaultContext, FaultError, fault_kind
from flight.robot.sim.faults import JointFault
from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.pacer import WORK_RATE, Pacer
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.state_file import StateFile
from flight.robot.sim.world import OPS_DIR, build_world
from flight.robot.sim.world_spec import WorldSpec
from shared.clock import Clock, SharedClock

__all__ = ["SimHost", "FaultError", "FaultyPlanner"]

log = logging.getLogger("flight.sim")
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
# The world goes on while the flight is down, the robot holding still: it comes to rest within
# seconds (a swinging bag, one sliding off a shelf), so a longer downtime adds only cost.
MAX_CATCH_UP_S = 60.0


class FaultyPlanner:
    """The planner with its first ``count`` plans failing (the harness's planning-failure fault)."""

    def __init__(self, planner: MotionPlanner, count: int) -> None:
        self._planner = planner
        self.remaining = count

    def __getattr__(self, name: str) -> Any:
        return getattr(self._planner, name)

    def plan_set(self, object: str, waypoint_set: str, state: Any, **kw: Any) -> Plan:
        if self.remaining > 0:
            self.remaining -= 1
            detail = "injected planning failure"
            return Plan(Outcome("plan", Reason.NO_PLAN, detail, object, waypoint_set, stamp=kw.get("stamp", 0.0)),
                        object, waypoint_set, None)
        return self._planner.plan_set(object, waypoint_set, state, **kw)


def _markers(objects_yaml: Path) -> dict[str, tuple[int, ...]]:
    return {name: tuple(m.id for m in spec.markers) for name, spec in load_dictionary(objects_yaml).objects.items()}


def _checked(faults: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The harness's faults with their parameters as the catalogue has them; :class:`FaultError`
    naming the fault and the parameter otherwise (the runner checked them already: this is the
    flight process's own guard against a hand-written ``--faults`` file)."""
    out = []
    for i, f in enumerate(faults):
        if not isinstance(f, dict) or not isinstance(f.get("name"), str) or not isinstance(f.get("params", {}), dict):
            raise FaultError(f"faults[{i}] must be {{\"name\": str, \"params\": {{...}}}}, got {f!r}")
        kind = fault_kind(f["name"])
        params = dict(f.get("params") or {})
        unknown = sorted(set(params) - set(kind.params))
        missing = [k for k, spec in kind.params.items() if k not in params and spec.required]
        if unknown or missing:
            raise FaultError(f"fault {kind.name}: unknown parameter(s) {unknown}, missing {missing} "
                             f"(it takes {', '.join(kind.params)})")
        out.append({"name": kind.name, "params": params})
    return out


def _world_faults(faults: Sequence[dict[str, Any]], seed: int, objects_yaml: Path) -> list[Any]:
    """Faults that shape the world from the start (markers, buckle, friction, camera noise, drive
    dropouts), made by the catalogue's factories."""
    markers = _markers(objects_yaml)
    out: list[Any] = []
    for i, f in enumerate(faults):
        kind = fault_kind(f["name"])
        if kind.applies is Applies.WORLD and kind.build is not None:
            out += kind.build(f["params"], FaultContext(seed=seed * 100 + i, markers=markers))
    return out


class SimHost:
    """The simulated world of one run: robot, oracle, faults, truth file, persisted state."""

    def __init__(self, run_dir: Path, clock: Clock, *, seed: int = 0, faults: Sequence[dict[str, Any]] = (),
                 world: WorldSpec | None = None, objects_yaml: Path = OPS_DIR / "objects.yaml",
                 map_yaml: Path = OPS_DIR / "map.yaml") -> None:
        self.run_dir = Path(run_dir)
        self.clock = clock
        self.faults = _checked(faults)
        self.seed = seed
        world = world if world is not None else WorldSpec()
        self.sim = Simulation(build_world(objects_yaml, map_yaml, faults=_world_faults(self.faults, seed, objects_yaml),
                                          spec=world))
        self._state = StateFile(self.run_dir / "world_state.bin")
        saved = self._state.read()
        if saved is not None and not self._restore(saved):
            saved = None
        self.restored = saved is not None
        idle_rate = WORK_RATE if isinstance(clock, SharedClock) and clock.master else None
        self.robot = MujocoRobot(self.sim, clock, pacer=Pacer(clock, idle_rate=idle_rate))
        self.oracle = WorldOracle(self.sim, self.robot)
        self._dropped = False
        self._truth_path = self.run_dir / "truth.json"
        self._last_truth: tuple[Any, ...] | None = None
        self._saved_at = float(self.sim.data.time)  # physics time of the last save
        self.mission_started: float | None = None
        if saved is not None:
            self._resume(saved)
        self.write_truth(force=True)

    # ------------------------------------------------------------------ faults
    def planner(self, planner: MotionPlanner) -> MotionPlanner | FaultyPlanner:
        """The planner, wrapped if the harness injected planning failures."""
        count = sum(int(f["params"]["count"]) for f in self.faults if fault_kind(f["name"]).applies is Applies.PLANNER)
        return FaultyPlanner(planner, count) if count else planner

    def on_mission_start(self, t: float) -> None:
        """Arm the faults timed from the start of the mission (not of the process)."""
        if self.mission_started is not None:
            return
        self.mission_started = t
        self._arm_timed_faults(t, before=None)
        log.info("mission started at %.3f; faults %s", t, self.faults)

    def _arm_timed_faults(self, t: float, before: float | None) -> None:
        """The faults timed from the mission's start ``t``; a joint fault due before ``before``
        (the world's time when a restarted flight process took it up) has fired already."""
        for i, f in enumerate(self.faults):
            kind = fault_kind(f["name"])
            if kind.applies is not Applies.MISSION or kind.build is None:
                continue
            for fault in kind.build(f["params"], FaultContext(seed=self.seed * 100 + i, since=t)):
                if isinstance(fault, JointFault):
                    fault.fired = before is not None and fault.at_time <= before
                self.oracle.inject(fault)

    # ------------------------------------------------------------------ truth (harness only)
    def truth(self) -> dict[str, Any]:
        o = self.oracle
        bag_out = o.bag_displacement()
        in_hand, on_floor, on_robot = o.bag_in_hand(), o.bag_on_floor(), o.bag_on_robot()
        bay = o.bag_bay()
        self._dropped = self._dropped or on_floor or on_robot
        fault = self.robot.fault_state()
        return {
            "t": round(self.clock.now(), 3),
            "objects": {n: {"position": [round(float(v), 5) for v in o.object_pose(n).position],
                            "quaternion": [round(float(v), 5) for v in o.object_pose(n).quaternion]}
                        for n in o.object_names()},
            "slot_bags": {slot: [round(v, 5) for v in p] for slot, p in o.slot_bags().items()},
            "strap_released": bool(o.strap_released()),
            "bag_out_m": round(bag_out, 4),
            "bag_clear": o.bag_clear(),
            "bag_in_hand": in_hand,
            "bag_on_floor": on_floor,
            "bag_on_robot": on_robot,
            "bag_dropped": self._dropped,
            "bag_held": in_hand and not self._dropped,
            "bag_bay": bay,
            "bag_on_shelf": bool(bay is not None and o.bag_on_shelf(bay)),
            "estop": bool(fault.estop),
            "estop_reasons": list(fault.faults),
            "faults": self.faults,
            "mission_started": self.mission_started,
        }

    def write_truth(self, *, force: bool = False) -> None:
        truth = self.truth()
        key = (truth["strap_released"], round(truth["bag_out_m"], 2), truth["bag_clear"], truth["estop"],
               truth["mission_started"], truth["bag_held"], truth["bag_dropped"], truth["bag_in_hand"],
               truth["bag_bay"], truth["bag_on_shelf"],
               round(tilt_deg(truth["objects"]["ctb"]["quaternion"]) / 2))  # a bag settling after its last other change
        if not force and key == self._last_truth:
            return
        self._last_truth = key
        tmp = self._truth_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(truth))
        os.replace(tmp, self._truth_path)

    # ------------------------------------------------------------------ persistence
    def _restore(self, saved: dict[str, Any]) -> bool:
        """The physics as saved (before the robot is built on it)."""
        state = np.frombuffer(saved["state"], dtype=np.float64)
        if state.size != mujoco.mj_stateSize(self.sim.model, _STATE_SPEC):
            log.warning("world state in %s does not fit this world; starting fresh", self._state.path)
            return False
        mujoco.mj_setState(self.sim.model, self.sim.data, state, _STATE_SPEC)
        mujoco.mj_forward(self.sim.model, self.sim.data)
        self.sim.released_at = saved["released_at"]
        return True

    def _resume(self, saved: dict[str, Any]) -> None:
        """A restarted flight process: the robot's controller takes up what it kept, the timed
        faults are armed again, and the world goes on for the time the flight was down."""
        self.robot.relatch(saved["controller"])
        self._dropped = bool(saved["dropped"])
        t_saved = float(saved["t"])
        if saved["mission_started"] is not None:
            self.mission_started = float(saved["mission_started"])
            self._arm_timed_faults(self.mission_started, before=t_saved)
        if isinstance(self.clock, SharedClock) and self.clock.master:
            self.clock.set_rate(WORK_RATE)  # the harness ran it while the flight was down; physics runs it now
        down = self.clock.now() - t_saved
        self.robot.hold_for(min(max(0.0, down), MAX_CATCH_UP_S), t_saved)
        self.save_state()
        log.info("world state restored from %s (saved at t=%.2f; %.2f s later the world went on %.2f s, the robot "
                 "holding)", self._state.path, t_saved, down, min(max(0.0, down), MAX_CATCH_UP_S))

    def save_state(self) -> None:
        state = np.empty(mujoco.mj_stateSize(self.sim.model, _STATE_SPEC))
        mujoco.mj_getState(self.sim.model, self.sim.data, state, _STATE_SPEC)
        self._state.write({"t": self.clock.now(), "state": state.tobytes(), "released_at": self.sim.released_at,
                           "controller": self.robot.latched(), "mission_started": self.mission_started,
                           "dropped": self._dropped})
        self._saved_at = float(self.sim.data.time)

    def tick(self) -> None:
        """Once per flight loop: truth on change; the world's state whenever physics ran."""
        self.write_truth()
        if float(self.sim.data.time) != self._saved_at:
            self.save_state()

    def close(self) -> None:
        self.write_truth(force=True)
        self.save_state()
        self._state.close()
        self.sim.close()
