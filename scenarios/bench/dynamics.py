"""``scenarios bench dynamics``: does the robot move like R2 (issue 12)?

Figures come in groups, each one function returning a dict of measured figures (``GROUPS``);
``TARGETS`` gives each figure's target for the table. To add figures, add a function to
``GROUPS`` and its targets to ``TARGETS``.

* ``model_figures``: ``gravcomp_arm_links``, the arm and hand bodies of the compiled flight world
  with gravity compensation (the arms must carry their own weight: 0).
* ``motion_figures``: a nominal remove-ctb mission in one process (sim host, autonomy, TaskForce
  engine on a ManualClock, seed ``SEED``), every servo tick watched from the physics: the peak
  joint speeds (``max_arm_joint_deg_s`` joint0..joint4, ``max_wrist_joint_deg_s``,
  ``max_neck_joint_deg_s``, ``max_waist_deg_s``, ``max_base_m_s`` the carriage's planar speed,
  ``max_base_yaw_deg_s``), and ``finger_close_s``, the shortest time any POWER close took from
  the command until the fingers stopped (on the handle or at the preset); plus the mission's
  ``mission_outcome`` and on-board ``task_time_s``.
* ``lift_figures``: the carriage's vertical slide driven through its whole range and back by the
  controller (the robot alone, on a ManualClock): ``max_lift_m_s`` its peak speed either way,
  ``lift_stroke_s`` the time up the range, ``lift_hold_mm`` how far it sags at the top holding
  the robot's weight, ``lift_effort_of_weight`` its drive's force there over that weight.
* ``hold_figures`` (:mod:`scenarios.bench._restraint_hold`): ``latched_hold_n``, the worst case
  over handles and outward directions of the largest pull the latched strap holds (no hand:
  a force applied at the handle), and ``released_hold_n``, what the released restraint adds to
  the force that starts the bag sliding.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.robot.description import CARRIAGE_Z_RANGE
from flight.robot.interface import HandPreset
from flight.robot.sim import model as robot_model
from flight.robot.sim.oracle import descends_from
from flight.robot.sim.controller import CONTROL_DT
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.simhost import SimHost
from scenarios.bench._restraint_hold import hold_figures
from scenarios.offline_link import offline_endpoint
from shared.clock import ManualClock
from shared.protocol import Command

SEED = 3
MAX_SIM_S = 400.0  # a mission still going after this has hung
# A hand has closed when every finger joint is slower than FINGERS_STILL (a quarter of the
# fingers' speed: fingers creeping around what they squeeze have closed) once one of them has
# moved FINGERS_MOVED since the command.
FINGERS_STILL = 0.35  # rad/s
FINGERS_MOVED = 0.3  # rad

FigureGroup = Callable[[], dict[str, Any]]
# figure -> (comparison, target), for the table
TARGETS: dict[str, tuple[str, float]] = {
    "max_arm_joint_deg_s": ("<=", 25.0),
    "max_wrist_joint_deg_s": ("<=", 40.0),
    "max_neck_joint_deg_s": ("<=", 30.0),
    "max_waist_deg_s": ("<=", 10.0),
    "max_base_m_s": ("<=", 0.1),
    "max_base_yaw_deg_s": ("<=", 10.0),
    "max_lift_m_s": ("<=", 0.1),
    "lift_hold_mm": ("<=", 3.0),
    "finger_close_s": (">=", 0.5),
    "gravcomp_arm_links": ("<=", 0),
    "task_time_s": ("<=", 180.0),
    "latched_hold_n": (">=", 150.0),
    "released_hold_n": ("<=", 5.0),
}
_ARM = tuple(f"{p}joint{i}" for p in ("r_", "l_") for i in range(5))
_WRIST = tuple(f"{p}{j}" for p in ("r_", "l_") for j in ("wrist_pitch", "wrist_yaw"))


def model_figures() -> dict[str, Any]:
    sim = Simulation()
    try:
        m = sim.model
        arm_roots = [sim.world.body(f"{p}link0") for p in ("r_", "l_")]
        arm_bodies = [b for b in range(m.nbody) if descends_from(m, b, arm_roots)]
        return {"gravcomp_arm_links": int(sum(1 for b in arm_bodies if m.body_gravcomp[b] != 0))}
    finally:
        sim.close()


class SpeedProbe:
    """A physics hook: peak joint speeds per group and the POWER closes of the hands."""

    def __init__(self, sim: Simulation) -> None:
        m = sim.model
        self._dof = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in robot_model.JOINT_NAMES}
        self.peak: dict[str, float] = {n: 0.0 for n in robot_model.JOINT_NAMES}
        self.base_peak = 0.0
        self.closes: list[float] = []
        self._closing: dict[str, tuple[float, np.ndarray]] = {}  # side -> (time, fingers) of its POWER command
        self._hand = {side: [self._dof[n] for n in joints] for side, joints in robot_model.HAND_JOINTS.items()}
        self._hand_q = {side: [int(m.jnt_qposadr[m.joint(n).id]) for n in joints]
                        for side, joints in robot_model.HAND_JOINTS.items()}

    def power_commanded(self, sim: Simulation, side: str) -> None:
        self._closing[side] = (float(sim.data.time), sim.data.qpos[self._hand_q[side]].copy())

    def on_tick(self, sim: Simulation, mission_time: float) -> None:
        v = sim.data.qvel
        for n, adr in self._dof.items():
            self.peak[n] = max(self.peak[n], abs(float(v[adr])))
        self.base_peak = max(self.base_peak, math.hypot(v[self._dof["carriage_x"]], v[self._dof["carriage_y"]]))
        t = float(sim.data.time)
        for side, (t0, q0) in list(self._closing.items()):
            moved = float(np.max(np.abs(sim.data.qpos[self._hand_q[side]] - q0)))
            if moved >= FINGERS_MOVED and float(np.max(np.abs(v[self._hand[side]]))) < FINGERS_STILL:
                self.closes.append(t - t0)
                del self._closing[side]

    def deg_s(self, names: tuple[str, ...]) -> float:
        return round(math.degrees(max(self.peak[n] for n in names)), 2)


def motion_figures() -> dict[str, Any]:
    run_dir = Path(tempfile.mkdtemp(prefix="bench-dynamics-"))
    clock = ManualClock()
    app = FlightApp(offline_endpoint(run_dir, clock), clock, {})
    host = SimHost(run_dir, clock, seed=SEED, faults=[])
    probe = SpeedProbe(host.sim)
    host.sim.world.hooks.append(probe)
    set_hand = host.robot.set_hand

    def watched_set_hand(side: Any, preset: HandPreset, effort: float = 1.0) -> None:
        set_hand(side, preset, effort)
        if HandPreset(preset) is HandPreset.POWER:
            probe.power_commanded(host.sim, side)

    host.robot.set_hand = watched_set_hand  # type: ignore[method-assign]
    auto = Autonomy(app, host.robot, clock, run_dir, "bench", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    try:
        mission = Command("remove-ctb", {})
        app.dispatcher.resolve(mission)(mission, app)
        assert auto.engine is not None
        while not auto.engine.finished and clock.now() < MAX_SIM_S and auto.tick():
            host.tick()
        return {
            "max_arm_joint_deg_s": probe.deg_s(_ARM),
            "max_wrist_joint_deg_s": probe.deg_s(_WRIST),
            "max_neck_joint_deg_s": probe.deg_s(robot_model.NECK_JOINTS),
            "max_waist_deg_s": probe.deg_s((robot_model.WAIST_JOINT,)),
            "max_base_m_s": round(probe.base_peak, 4),
            "max_base_yaw_deg_s": probe.deg_s(("carriage_yaw",)),
            "finger_close_s": round(min(probe.closes), 3) if probe.closes else None,
            "finger_closes": len(probe.closes),
            "mission_outcome": auto.engine.outcome,
            "task_time_s": round(clock.now(), 1),
            "seed": SEED,
        }
    finally:
        auto.close()
        host.close()


def lift_figures() -> dict[str, Any]:
    sim = Simulation()
    try:
        robot = MujocoRobot(sim, ManualClock())
        lift = ("carriage_z",)
        lo, hi = CARRIAGE_Z_RANGE
        dof = int(sim.model.jnt_dofadr[sim.model.joint("carriage_z").id])
        peak, strokes = 0.0, []
        for goal in (hi, lo):
            robot.command_positions(lift, np.array([goal]))
            t0 = robot.now()
            while robot.now() - t0 < 2 * (hi - lo) / 0.1 + 5:  # twice the stroke at the slide's limit
                robot.advance(CONTROL_DT)
                peak = max(peak, abs(float(sim.data.qvel[dof])))
                if abs(robot.joint_state().get("carriage_z") - goal) < 0.001:
                    strokes.append(robot.now() - t0)
                    break
            if goal == hi:  # held at the top: the drive carries the robot
                robot.advance(2.0)
                state = robot.joint_state()
                sag = hi - state.get("carriage_z")
                weight = float(sim.model.body_subtreemass[sim.world.body("carriage")] * -sim.model.opt.gravity[2])
                effort = float(state.effort[state.names.index("carriage_z")]) / weight
        return {"max_lift_m_s": round(peak, 4), "lift_stroke_s": round(strokes[0], 2) if strokes else None,
                "lift_hold_mm": round(sag * 1000, 2), "lift_effort_of_weight": round(effort, 3)}
    finally:
        sim.close()


GROUPS: list[FigureGroup] = [model_figures, lift_figures, motion_figures, hold_figures]


def _meets(value: Any, target: tuple[str, float]) -> str:
    if not isinstance(value, (int, float)):
        return "?"
    op, limit = target
    return "ok" if (value <= limit if op == "<=" else value >= limit) else "MISSED"


def run(quiet: bool) -> dict[str, Any]:
    figures: dict[str, Any] = {}
    for group in GROUPS:
        figures.update(group())
    if not quiet:
        print("R2-like dynamics (issue 12): measured in the simulation")
        for key, value in figures.items():
            target = TARGETS.get(key)
            goal = f"{target[0]} {target[1]:g}" if target else ""
            verdict = _meets(value, target) if target else ""
            print(f"  {key:24s} {value!s:>12}   {goal:>8} {verdict}")
    return figures
