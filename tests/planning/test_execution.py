"""Plans executed in the flight world: the hand reaches each waypoint, the buckle press releases
the strap, and faults and unexpected forces end the execution with their reasons.

The oracle stands in for perception (templates placed at the true poses) and judges the
result; the planner and executor never see it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flight.geometry import compose, rotation_of
from flight.control.executor import Execution, run
from flight.control.outcome import Reason
from flight.planning.motion import Plan
from tests.planning.flight_world import PlanningWorldFixture


@pytest.fixture()
def world() -> PlanningWorldFixture:
    w = PlanningWorldFixture()
    w.go_to_station()
    w.place_from_truth("ctb", "restraint")
    return w


def _truth_error(w: PlanningWorldFixture, obj: str, waypoint_set: str, index: int, truth_pose) -> tuple[float, float]:
    """Reached site (robot FK from the encoders) against the waypoint placed on the TRUE object
    pose: position error and the angle between the approach axes (+z; the turn about it is free
    where the template allows it)."""
    wp = w.scene.get(obj).template.waypoint_set(waypoint_set).waypoints[index]
    target = compose(truth_pose, wp.pose)
    reached = w.kin.site_pose(w.kin.q_of(w.robot.joint_state()), wp.site)
    dp = float(np.linalg.norm(reached.position - target.position))
    za, zb = rotation_of(reached).apply([0, 0, 1]), rotation_of(target).apply([0, 0, 1])
    angle = float(np.degrees(np.arccos(np.clip(za @ zb, -1, 1))))
    if wp.free_yaw != "any" and len(wp.free_yaw) == 1:
        angle = float(np.degrees((rotation_of(reached).inv() * rotation_of(target)).magnitude()))
    return dp, angle


def _one(w: PlanningWorldFixture, obj: str, waypoint_set: str, index: int) -> Plan:
    plan = w.plan(obj, waypoint_set, first=index, last=index)
    assert plan.ok, plan.outcome.detail
    return plan


def test_press_releases_the_strap_and_every_waypoint_is_reached(world: PlanningWorldFixture) -> None:
    truth = world.oracle.object_pose("restraint")
    for i in range(3):
        outcome, execution = world.execute(_one(world, "restraint", "press_button", i))
        assert outcome.ok, outcome.detail
        if i == 1:
            # the push aims past the button's face and the released buckle leaves: judged by force
            assert execution.figures["peak_force_n"][0] >= 8.0
            assert world.oracle.strap_released() or not world.sim.latched
            continue
        dp, da = _truth_error(world, "restraint", "press_button", i, truth)
        assert dp < 0.01 and da < 3.0, (i, dp, da)
        assert execution.figures["reach_mm"][0] < 10 and execution.figures["reach_deg"][0] < 3
    world.robot.advance(1.0)
    assert world.oracle.strap_released()


def test_hand_reaches_the_front_handle(world: PlanningWorldFixture) -> None:
    truth = world.oracle.object_pose("ctb")
    outcome, _ = world.execute(_one(world, "ctb", "front_handle_right", 0))
    assert outcome.ok, outcome.detail
    dp, da = _truth_error(world, "ctb", "front_handle_right", 0, truth)
    assert dp < 0.01 and da < 3.0
    plan = _one(world, "ctb", "front_handle_right", 1)
    # reaching only: the approach without closing the hand
    seg = plan.segments[0]
    plan.segments[0] = replace(seg, waypoint=replace(seg.waypoint, on_arrival=None, touch=None))
    outcome, _ = world.execute(plan)
    assert outcome.ok, outcome.detail
    dp, da = _truth_error(world, "ctb", "front_handle_right", 1, truth)
    assert dp < 0.01 and da < 3.0


def test_estop_during_a_motion_ends_with_fault(world: PlanningWorldFixture) -> None:
    plan = _one(world, "restraint", "press_button", 0)
    execution = Execution(world.robot, world.kin, plan, world.clock)
    for _ in range(60):
        assert execution.step(0.02) is None
    world.robot.trigger_estop("test e-stop")
    outcome = run(execution)
    assert outcome.reason is Reason.FAULT and "e-stop" in outcome.detail
    assert outcome.kind == "execute" and outcome.waypoint == "prepress"


def test_template_too_deep_gives_unexpected_force(world: PlanningWorldFixture) -> None:
    # the template 3 cm high and 1 cm deep: the finger misses the button and rams the housing,
    # soft arm and all (deeper, the press line would run into the bag and is not planned)
    world.scene.set_offset("restraint", (0.01, 0.0, 0.03))
    outcome, _ = world.execute(_one(world, "restraint", "press_button", 0))
    assert outcome.ok, outcome.detail
    outcome, _ = world.execute(_one(world, "restraint", "press_button", 1))
    assert outcome.reason is Reason.UNEXPECTED_FORCE, outcome.detail
    assert outcome.figures["force_n"] > 60


def test_a_free_motion_cut_short_backs_out_to_where_it_started(world: PlanningWorldFixture) -> None:
    # stopped on its way (it met something), the arm goes back along the path it came: where it
    # stopped it may stand against what it met and between the cameras and the bag's markers
    plan = _one(world, "ctb", "front_handle_right", 0)
    seg = plan.segments[0]
    assert not seg.waypoint.cartesian
    names, start = seg.trajectory.joint_names, seg.trajectory.positions[0]

    def arm() -> np.ndarray:
        state = world.robot.joint_state()
        return np.array([state.get(n) for n in names])

    whole = float(np.max(np.abs(seg.trajectory.positions[-1] - start)))
    execution = Execution(world.robot, world.kin, plan, world.clock)
    for _ in range(int(0.5 * float(seg.trajectory.times[-1]) / 0.05)):
        assert execution.step(0.05) is None
    world.robot.stop()
    assert 0.2 * whole < float(np.max(np.abs(arm() - start))) < 0.9 * whole  # part-way
    back = execution.back_out(world.planner.limits("right"))
    assert back is not None and np.allclose(back.positions[-1], start)
    world.robot.start_trajectory(back)
    for _ in range(400):
        if not world.robot.trajectory_status().active:
            break
        world.robot.advance(0.05)
    world.robot.advance(0.5)
    assert float(np.max(np.abs(arm() - start))) < 0.02
