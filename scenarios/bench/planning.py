"""``scenarios bench planning``: IK and planning times over the segments of the remove-the-bag
task (press the buckle's button, then the bag's front handle with the right hand), planned
against the planner's own world (robot model, ops/map.yaml, templates) from the rack_front
station, with the templates placed at the nominal poses jittered by perception-sized errors
(+-1 cm, +-2 deg) so that every trial is a different problem."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from flight.geometry import compose, pose_from_rpy_deg
from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.planning.kinematics import Kinematics
from flight.planning.motion import ARM_JOINTS, MotionPlanner
from flight.planning.world import PlanningWorld, load_map
from flight.robot.interface import JointState
from flight.robot.sim import model as robot_model
from flight.robot.hands import preset_targets
from flight.robot.sim.restraint import housing_pose
from flight.robot.sim.world import BAG_HALF, BAG_POSE
from flight.stations import load_stations

TASK = (("restraint", "restraint_buckle", "press_button"), ("ctb", "ctb", "front_handle_right"))
TRIALS = 20


def _station_state(kin: Kinematics) -> JointState:
    joints = dict(robot_model.HOME_POSTURE)
    joints.update(load_stations()["rack_front"])
    q = np.array([joints[n] for n in kin.joint_names])
    return JointState(kin.joint_names, q, np.zeros_like(q), np.zeros_like(q), 0.0)


def run(quiet: bool) -> dict:
    xml = robot_model.robot_mjcf()
    kin = Kinematics(xml)
    scene = PlanningScene(TemplateLibrary())
    world = PlanningWorld(xml, load_map(), scene)
    planner = MotionPlanner(world, kin, hand_pose=lambda side, preset: preset_targets(preset, robot_model.HAND_JOINTS[side]))
    nominal = {"restraint": pose_from_rpy_deg(housing_pose(BAG_POSE, BAG_HALF)[0], [0, 0, 180]), "ctb": pose_from_rpy_deg(BAG_POSE[0], [0, 0, 180])}
    rng = np.random.default_rng(0)
    ik_ms: list[float] = []
    plan_ms: list[float] = []
    exact: list[bool] = []
    failures: list[str] = []
    for _ in range(TRIALS):
        for obj, template, _s in TASK:
            jitter = pose_from_rpy_deg(rng.uniform(-0.01, 0.01, 3), rng.uniform(-2, 2, 3))
            scene.on_upsert(SimpleNamespace(object=obj, template=template, pose=compose(nominal[obj], jitter), stamp=0.0))
        state = _station_state(kin)
        for obj, _t, waypoint_set in TASK:
            plan = planner.plan_set(obj, waypoint_set, state)
            for seg in plan.segments:
                plan_ms.append(seg.plan_ms)
                exact.append(seg.exact)
                if not seg.waypoint.cartesian:
                    ik_ms.append(seg.ik_ms)
            if not plan.ok:
                exact.append(False)  # the failing segment
                failures.append(f"{waypoint_set}: {plan.outcome.reason.value} ({plan.outcome.detail[:80]})")
                break
            # the next set starts where this one ends
            q = state.position.copy()
            for n, v in zip(ARM_JOINTS[plan.side], plan.segments[-1].q_goal):
                q[state.names.index(n)] = v
            state = JointState(state.names, q, state.velocity, state.effort, 0.0)
    figures = {
        "ik_ms": float(np.median(ik_ms)) if ik_ms else float("nan"),
        "ik_ms_p95": float(np.percentile(ik_ms, 95)) if ik_ms else float("nan"),
        "plan_ms_median": float(np.median(plan_ms)) if plan_ms else float("nan"),
        "plan_ms_p95": float(np.percentile(plan_ms, 95)) if plan_ms else float("nan"),
        "exact_share": float(np.mean(exact)) if exact else 0.0,
        "segments": len(exact),
        "trials": TRIALS,
        "failures": failures,
    }
    if not quiet:
        print(f"planning benchmark: {TRIALS} trials of the remove-the-bag task ({len(exact)} segments), rack_front station")
        print(f"  IK per free waypoint      {figures['ik_ms']:8.2f} ms median, {figures['ik_ms_p95']:.2f} ms p95   (target <= 5)")
        print(f"  plan per segment          {figures['plan_ms_median']:8.1f} ms median                 (target <= 100)")
        print(f"                            {figures['plan_ms_p95']:8.1f} ms p95                    (target <= 500)")
        print(f"  exact solutions           {figures['exact_share'] * 100:8.1f} %                         (target >= 99)")
        for f in failures:
            print(f"  failed: {f}")
    return figures
