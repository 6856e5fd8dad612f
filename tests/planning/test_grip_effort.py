"""The executor closes the hand at the waypoint's grip effort: the finger servos' torques stay
within that share of their limits (read from the joint state), and a full effort squeezes the
CTB's handle with most of the fingers' torque. (The fingers close at their speed limit, so a soft
grip wraps the bar as far as a full one: the effort sets how hard, not how far.)"""

from __future__ import annotations

from dataclasses import replace

from flight.control.executor import ExecutorConfig
from flight.robot.sim.model import HAND_JOINTS, joint_specs
from tests.planning.flight_world import PlanningWorldFixture

FINGERS = [n for n in HAND_JOINTS["right"] if "thumb" not in n]
GRIP_FORCE_MAX_N = 250.0


def _close_on_handle(effort: float) -> tuple[float, float]:
    """Hook the front handle at ``effort``: (largest finger torque over its limit, summed finger
    flexion in rad)."""
    w = PlanningWorldFixture()
    w.go_to_station()
    w.place_from_truth("ctb", "restraint")
    plan = w.plan("ctb", "front_handle_right", first=0, last=1)
    assert plan.ok, plan.outcome.detail
    grasp = plan.segments[-1]
    plan.segments[-1] = replace(grasp, waypoint=replace(grasp.waypoint, effort=effort, touch=None))
    # the latched strap holds the bag against the hook, so the squeeze loads the wrist more
    # than on a released bag: the wrist's limit is not what this test is about
    outcome, _ = w.execute(plan, ExecutorConfig(grip_force_max=GRIP_FORCE_MAX_N))
    assert outcome.ok, outcome.detail
    state = w.robot.joint_state()
    specs = joint_specs()
    share = max(abs(float(state.effort[state.names.index(n)])) / specs[n].force for n in FINGERS)
    return share, sum(state.get(n) for n in FINGERS)


def test_soft_grip_keeps_the_finger_torques_within_its_effort() -> None:
    soft_share, soft_flex = _close_on_handle(0.3)
    assert soft_share <= 0.3 + 1e-6, soft_share
    assert soft_share > 0.15  # the servos push on the bar as hard as the effort allows
    full_share, full_flex = _close_on_handle(1.0)
    assert full_share > 0.8, full_share
    assert min(soft_flex, full_flex) > 6.0, (soft_flex, full_flex)  # both wrap the bar
