"""Finishing a lift with the carriage's slide (`make_up_lift`) on the simulated robot: where the
hand stands short of the lift's end, the carriage rises until the encoders put it there; where
the arm got there, nothing moves; a load on the wrist far above any bag's weight stops the rise."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.affordance.template import Tolerance
from flight.robot.interface import Pose, Wrench
from flight.robot.joints import CARRIAGE_JOINTS
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture, station_joints

Z = CARRIAGE_JOINTS[2]


def _rig_with_lift_planned(dz: float) -> tuple[TaskRig, float]:
    """The hand at the rack with a lift of ``dz`` planned (kept as step ``lift``) and not run:
    the hand stands ``dz`` short of the plan's end, as a loaded arm that sagged would."""
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    f.place_from_truth("ctb", "restraint")
    rig = TaskRig(f)
    state = f.robot.joint_state()
    start = f.planner.site_pose("right", state)
    goal = Pose(np.asarray(start.position) + [0.0, 0.0, dz], start.quaternion)
    plan = f.planner.plan_hand_line("right", goal, state, holding="ctb", force_max=150.0,
                                    tolerance=Tolerance(0.08, np.deg2rad(15.0)))
    assert plan.ok, plan.outcome
    rig.memory.planned("lift", plan, {}, None)
    return rig, float(goal.position[2])


def _palm_z(rig: TaskRig) -> float:
    return float(rig.world.planner.site_pose("right", rig.world.robot.joint_state()).position[2])


def _load_as_the_slide_rises(rig: TaskRig, load_at: Callable[[float], float]) -> float:
    """The wrist carries ``load_at(risen)`` N more than it reads, ``risen`` the metres the slide has
    risen since now. Returns the slide's height now."""
    robot = rig.world.robot
    real, z0 = robot.wrist_wrench, robot.joint_state().get(Z)

    def loaded(side: str) -> Wrench:
        w = real(side)
        return Wrench(np.asarray(w.force) + [0.0, 0.0, load_at(robot.joint_state().get(Z) - z0)], w.torque, w.stamp)

    robot.wrist_wrench = loaded  # type: ignore[method-assign]
    return z0


def _bag_on_the_ledge(rig: TaskRig, resting_n: float, hanging_n: float, hangs_after_m: float) -> float:
    """A bag whose back rests on the ledge: the wrist carries ``resting_n`` before the slide rises
    and more with every mm it rises, ``hanging_n`` (its weight) once it has risen
    ``hangs_after_m`` and the bag hangs. Returns the slide's height at the start."""
    return _load_as_the_slide_rises(
        rig, lambda risen: resting_n + (hanging_n - resting_n) * min(1.0, max(0.0, risen) / hangs_after_m))


def test_a_hand_short_of_the_lift_end_is_raised_there_and_the_carry_keeps_that_height_when_told() -> None:
    rig, target_z = _rig_with_lift_planned(0.045)
    rig.services.stations["carry_clear"] = station_joints("carry_clear")
    z0 = rig.world.robot.joint_state().get(Z)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=30.0)
    assert outcome == "succeeded", events
    done = payload(events, "finish", "done")
    assert done["rounds"] >= 1 and done["probes"] == 1  # an empty hand: the first step up lifts no more
    assert -0.01 <= _palm_z(rig) - target_z <= 0.02  # the line's end, and the one probing step over it
    risen = rig.world.robot.joint_state().get(Z) - z0
    assert risen == pytest.approx(0.045 + 0.01, abs=0.01)  # the slide did it
    # the carry off a lower shelf stands the carriage down, unless told to keep the height
    carry = {"station": "carry_clear", "object": "ctb", "stand_off": [1.625, -0.25, 180.0], "reach_top_m": 1.23}
    for keep, want in ((True, z0 + risen), (False, 0.0)):
        outcome, events = rig.run(("carry", "move_near_object", {**carry, "keep_height": keep}), max_s=60.0)
        assert outcome == "succeeded", events
        assert rig.world.robot.joint_state().get(Z) == pytest.approx(want, abs=0.012), keep


def test_a_hand_at_the_lift_end_is_left_where_it_is_when_rising_takes_no_more_weight() -> None:
    rig, _ = _rig_with_lift_planned(0.005)
    z0 = rig.world.robot.joint_state().get(Z)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift", "probe_m": 0.0}), max_s=30.0)
    assert outcome == "succeeded", events
    assert payload(events, "finish", "done")["rounds"] == 0
    assert rig.world.robot.joint_state().get(Z) == pytest.approx(z0, abs=1e-3)


def test_the_slide_rises_on_while_each_step_takes_more_of_the_bags_weight() -> None:
    # an 8 kg bag whose back rests on the ledge until the hand is 35 mm higher: the wrist's load
    # grows with the rise, then stays at the bag's weight
    rig, _ = _rig_with_lift_planned(0.005)
    robot = rig.world.robot
    z0 = _bag_on_the_ledge(rig, 40.0, 80.0, 0.035)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=60.0)
    assert outcome == "succeeded", events
    done = payload(events, "finish", "done")
    risen = robot.joint_state().get(Z) - z0
    assert 0.035 <= risen <= 0.035 + 0.021 and not done["limited"], done  # one step past the plateau, at most two
    assert done["weight_n"] == pytest.approx(80.0, abs=3.0)


def test_a_wrist_load_far_over_any_bag_stops_the_rise() -> None:
    rig, _ = _rig_with_lift_planned(0.08)
    robot = rig.world.robot
    real = robot.wrist_wrench

    def caught(side: str) -> Wrench:  # the bag jammed under the shelf above as the robot rises
        w = real(side)
        return Wrench(np.asarray(w.force) + [0.0, 0.0, 400.0], w.torque, w.stamp) if robot.trajectory_status().active else w

    robot.wrist_wrench = caught  # type: ignore[method-assign]
    z0 = robot.joint_state().get(Z)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=30.0)
    assert outcome == "failed", events
    assert payload(events, "finish", "failed")["reason"] == "unexpected_force"
    assert robot.joint_state().get(Z) - z0 < 0.03  # stopped early in the rise


def test_no_lift_on_record_fails_with_a_reason() -> None:
    f = PlanningWorldFixture()
    rig = TaskRig(f)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=5.0)
    assert outcome == "failed"
    assert payload(events, "finish", "failed")["reason"] == "no_plan"


def test_a_bag_over_the_arms_payload_is_not_hung_the_slide_goes_back_down() -> None:
    # a 12 kg bag: its back on the ledge, the wrist takes more of its 118 N as the slide rises,
    # past the 88 N one arm may carry before the bag would hang
    rig, _ = _rig_with_lift_planned(0.06)
    robot = rig.world.robot
    z0 = _bag_on_the_ledge(rig, 60.0, 118.0, 0.05)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=60.0)
    assert outcome == "failed", events
    failed = payload(events, "finish", "failed")
    assert failed["reason"] == "over_payload", failed
    assert 88.0 < failed["weight_n"] < 100.0 and 10.0 < failed["risen_mm"] < 35.0, failed  # stopped on the way up
    assert robot.joint_state().get(Z) == pytest.approx(z0, abs=2e-3)  # and back down where it began


def test_a_bag_within_the_payload_is_lifted_until_it_hangs() -> None:
    rig, _ = _rig_with_lift_planned(0.03)
    _bag_on_the_ledge(rig, 40.0, 78.5, 0.03)  # an 8 kg bag, hanging once the slide has risen 3 cm
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=60.0)
    assert outcome == "succeeded", events
    assert payload(events, "finish", "done")["weight_n"] == pytest.approx(78.5, abs=3.0)


def test_a_bag_over_what_the_hooks_hold_together_is_not_hung() -> None:
    # an 8 kg bag, within one arm's payload, over what the hands' hooks are given to hold (70 N)
    rig, _ = _rig_with_lift_planned(0.06)
    z0 = _bag_on_the_ledge(rig, 40.0, 78.5, 0.05)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift", "total_n": 70.0}), max_s=60.0)
    failed = payload(events, "finish", "failed")
    assert outcome == "failed" and failed["reason"] == "over_payload" and failed["side"] == "both", failed
    assert 70.0 < failed["weight_n"] < 78.5 and "together" in failed["detail"], failed
    assert rig.world.robot.joint_state().get(Z) == pytest.approx(z0, abs=2e-3)


def test_a_bag_that_comes_out_of_the_hook_as_the_slide_rises_fails_the_lift() -> None:
    # 7009's world at 22.3 min: 75 N on the wrist, then nothing once the slide had risen a little
    rig, _ = _rig_with_lift_planned(0.04)
    _load_as_the_slide_rises(rig, lambda risen: 75.0 if risen < 0.02 else 0.0)
    outcome, events = rig.run(("finish", "make_up_lift", {"step": "lift"}), max_s=60.0)
    assert outcome == "failed", events
    failed = payload(events, "finish", "failed")
    assert failed["reason"] == "not_held" and failed["peak_n"] == pytest.approx(75.0, abs=2.0), failed
