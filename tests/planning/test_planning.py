"""Plans to the bag's handles and the buckle against the planner's own world (robot model, map,
templates): collision-free under an independent dense re-check, failures as reasons, offsets."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.geometry import compose, pose_error, pose_from_rpy_deg
from flight.control.outcome import Reason
from flight.planning.collision import CollisionChecker
from flight.planning.motion import ARM_JOINTS, MotionPlanner, Plan, PlannerConfig
from flight.planning.trajectory import finite_difference_peaks
from flight.task_library.affordance import plan_first
from tests.planning.conftest import CTB_POSE, Planning, place


def _mirrored_station(p: Planning):
    """The left arm's turn: the carriage on the other side, the left arm in the right's ready pose."""
    right = {n: float(p.state().get(n)) for n in ARM_JOINTS["right"]}
    return p.state(carriage_y=-0.15, **{l: right[r] for r, l in zip(ARM_JOINTS["right"], ARM_JOINTS["left"])})


def _dense_recheck(p: Planning, plan: Plan, state) -> None:
    """Independent of the planner's own checks: every 2 mrad, no penetration of the rack or the
    other template (nor of the robot beyond the model's slack); the touched object only on
    Cartesian motions."""
    p.world.set_state(state)
    group = ARM_JOINTS[plan.side]
    strict = CollisionChecker(p.world, group, clearance=0.0)
    touching = CollisionChecker(p.world, group, clearance=0.0, allowed_objects=(plan.object,))
    for seg in plan.segments:
        checker = touching if seg.waypoint.cartesian else strict
        ok, bad = checker.check_path(seg.trajectory.positions, max_step=0.002, clearance=0.0)
        assert ok, f"{seg.waypoint.name}: {checker.contacts(bad, 0.0)}"
        vel, acc = finite_difference_peaks(seg.trajectory.times, seg.trajectory.positions)
        assert np.all(vel <= p.planner.limits(plan.side).velocity * (1 + 1e-6))
        assert np.all(acc <= p.planner.config.acceleration * (1 + 1e-6))


@pytest.mark.parametrize(
    "obj, waypoint_set, left",
    [("restraint", "press_button", False), ("ctb", "front_handle_right", False), ("ctb", "front_handle_left", True)],
)
def test_plans_reach_the_targets_without_collision(planning: Planning, obj: str, waypoint_set: str, left: bool) -> None:
    state = _mirrored_station(planning) if left else planning.state()
    plan = planning.planner.plan_set(obj, waypoint_set, state)
    assert plan.ok, plan.outcome.detail
    wset = planning.scene.get(obj).template.waypoint_set(waypoint_set)
    assert [s.waypoint.name for s in plan.segments] == [w.name for w in wset.waypoints]
    assert all(s.exact for s in plan.segments)
    planning.world.set_state(state)
    base = planning.world.qpos[: planning.kin.model.nq].copy()
    adr = planning.world.joint_qadr(ARM_JOINTS[plan.side])
    for seg, target in zip(plan.segments, planning.planner.targets(obj, waypoint_set)):
        q = base.copy()
        q[adr] = seg.q_goal
        reached = planning.kin.site_pose(q, seg.waypoint.site)  # pinocchio FK, not the planner's MuJoCo
        dp, da = pose_error(reached, seg.target)
        assert dp < seg.waypoint.tolerance.position / 4 + 1e-9 and da < seg.waypoint.tolerance.angle / 4 + 1e-9
        # the chosen turn is about the site's approach axis only: position and that axis match
        np.testing.assert_allclose(seg.target.position, target.position, atol=1e-9)
    _dense_recheck(planning, plan, state)


def test_unreachable_waypoint_fails_with_a_reason(planning: Planning) -> None:
    place(planning.scene, "ctb", "ctb", pose_from_rpy_deg([2.9, 0.0, 1.21], [0, 0, 180]))  # behind the rack
    try:
        t0 = time.perf_counter()
        plan = planning.planner.plan_set("ctb", "front_handle_right", planning.state())
        assert time.perf_counter() - t0 < 5.0
        assert not plan.ok and plan.outcome.reason is Reason.NO_IK
        assert plan.outcome.waypoint == "pregrasp" and "mm" in plan.outcome.detail
        assert plan.outcome.kind == "plan" and plan.segments == []
    finally:
        place(planning.scene, "ctb", "ctb", CTB_POSE)


def test_start_in_collision_and_unknown_names(planning: Planning) -> None:
    # a template placed over the hand: the start itself collides
    palm = planning.kin.site_pose(planning.kin.q_of(planning.state()), "r_palm")
    place(planning.scene, "box", "ctb", compose(palm, pose_from_rpy_deg([0, 0, 0], [0, 0, 0])))
    try:
        plan = planning.planner.plan_set("restraint", "press_button", planning.state())
        assert plan.outcome.reason is Reason.COLLISION and "start in collision" in plan.outcome.detail
    finally:
        planning.scene.on_remove("box")
    assert planning.planner.plan_set("ctb", "no_such_set", planning.state()).outcome.reason is Reason.NO_PLAN
    assert planning.planner.plan_set("drill", "grab", planning.state()).outcome.reason is Reason.NO_PLAN
    with pytest.raises(ValueError, match="known"):
        MotionPlanner(planning.world, planning.kin, PlannerConfig(planner="Dijkstra"))


def test_offset_moves_the_next_plan_by_exactly_the_offset(planning: Planning) -> None:
    before = planning.planner.plan_set("restraint", "press_button", planning.state())
    assert before.ok
    offset = np.array([0.0, 0.012, -0.02])
    planning.scene.set_offset("restraint", offset)
    try:
        after = planning.planner.plan_set("restraint", "press_button", planning.state())
        assert after.ok
        for a, b in zip(before.segments, after.segments):
            np.testing.assert_allclose(b.target.position - a.target.position, offset, atol=1e-9)
        for a, b in zip(planning.planner.targets("restraint", "press_button"), before.segments):
            np.testing.assert_allclose(a.position - b.target.position, offset, atol=1e-9)
    finally:
        planning.scene.set_offset("restraint", (0, 0, 0))


def test_another_ompl_planner_by_name(planning: Planning) -> None:
    planner = MotionPlanner(planning.world, planning.kin, PlannerConfig(planner="RRT"))
    plan = planner.plan_set("restraint", "press_button", planning.state(), last=0)
    assert plan.ok and len(plan.segments) == 1, plan.outcome.detail


def test_the_same_queries_plan_the_same_paths_on_a_fresh_planner(planning: Planning) -> None:
    def queries(planner: MotionPlanner) -> list[np.ndarray]:
        plans = [planner.plan_set(o, w, planning.state()) for o, w in
                 (("ctb", "front_handle_right"), ("restraint", "press_button"), ("ctb", "front_handle_right"))]
        assert all(p.ok for p in plans), [p.outcome.detail for p in plans]
        return [s.trajectory.positions for p in plans for s in p.segments]

    first = queries(MotionPlanner(planning.world, planning.kin, hand_pose=planning.planner.hand_pose))
    again = queries(MotionPlanner(planning.world, planning.kin, hand_pose=planning.planner.hand_pose))
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_low_button_is_pressed_with_the_hand_turned_clear_of_the_shelf(planning: Planning) -> None:
    # a half CTB's strap crosses 7 cm above the shelf: at the turns nearest the ready hand the
    # palm hangs 3-7 mm over the shelf whatever the arm does, so the IK drops those turns (not
    # just their seeds) and finds one that keeps the planner's clearance
    planning.scene.set_offset("restraint", (0.0, 0.0, -0.054))
    try:
        plan = planning.planner.plan_set("restraint", "press_button", planning.state())
        assert plan.ok, plan.outcome.detail
        _dense_recheck(planning, plan, planning.state())
        planning.world.set_state(planning.state())
        checker = CollisionChecker(planning.world, ARM_JOINTS["right"], clearance=planning.planner.config.clearance)
        assert checker.valid(plan.segments[0].q_goal), checker.contacts(plan.segments[0].q_goal)
    finally:
        planning.scene.set_offset("restraint", (0, 0, 0))


def test_a_deeper_push_moves_only_the_push_along_its_axis(planning: Planning) -> None:
    before = planning.planner.plan_set("restraint", "press_button", planning.state())
    after = planning.planner.plan_set("restraint", "press_button", planning.state(), push_deeper=0.008)
    assert before.ok and after.ok, (before.outcome.detail, after.outcome.detail)
    for a, b in zip(before.segments, after.segments, strict=True):
        shift = b.target.position - a.target.position
        if a.waypoint.name == "press":  # the push, along the fingertip's +z (into the button)
            axis = Rotation.from_quat(np.roll(a.target.quaternion, -1)).apply([0, 0, 1])
            np.testing.assert_allclose(shift, 0.008 * axis, atol=1e-9)
        else:
            np.testing.assert_allclose(shift, 0.0, atol=1e-9)
    refused = planning.planner.plan_set("restraint", "press_button", planning.state(), push_deeper=0.05)
    assert refused.outcome.reason is Reason.NO_PLAN and "push_deeper" in refused.outcome.detail


def test_a_button_too_low_for_the_straight_push_is_pushed_from_above(planning: Planning) -> None:
    # 4-5 cm over the shelf (a low marker's estimate of a half CTB's button): no turn of the
    # hand leaves the forearm room for the straight push; the template's push from 30 deg above
    # the axis does, and the press step plans its alternate
    planning.scene.set_offset("restraint", (0.0, 0.0, -0.075))
    try:
        straight = planning.planner.plan_set("restraint", "press_button", planning.state())
        assert straight.outcome.reason is Reason.COLLISION, straight.outcome.detail
        plan = plan_first(planning.planner, "restraint", ["press_button", "press_button_from_above"], planning.state())
        assert plan.ok and plan.waypoint_set == "press_button_from_above", plan.outcome.detail
        _dense_recheck(planning, plan, planning.state())
        push = Rotation.from_quat(np.roll(plan.segments[1].target.quaternion, -1)).apply([0, 0, 1])
        assert push[2] == pytest.approx(-0.5, abs=1e-6)  # going in and down at 30 deg
        # none can: the first's failure, naming what the other met
        failed = plan_first(planning.planner, "restraint", ["press_button", "press_button"], planning.state())
        assert not failed.ok and failed.waypoint_set == "press_button" and "(also press_button:" in failed.outcome.detail
    finally:
        planning.scene.set_offset("restraint", (0, 0, 0))
