"""A lift of what the hand holds (`plan_hand_line`): a straight line of the closed hand from
where it is, run at the arm's full stiffness, whose end stays put when the loaded arm stopped
short and the step plans again."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.affordance.template import Tolerance
from flight.control.outcome import Outcome, Reason
from flight.planning.motion import Plan
from flight.robot.interface import Pose
from flight.task_library.memory import StepMemory
from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from shared.clock import ManualClock
from tests.planning.flight_world import PlanningWorldFixture



def test_a_hand_line_lifts_the_palm_by_the_offset_at_full_stiffness() -> None:
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    f.place_from_truth("ctb", "restraint")
    stiffness: list[float] = []
    set_stiffness = f.robot.set_arm_stiffness
    f.robot.set_arm_stiffness = lambda side, k: (stiffness.append(k), set_stiffness(side, k))  # type: ignore[method-assign]
    state = f.robot.joint_state()
    start = f.planner.site_pose("right", state)
    goal = Pose(np.asarray(start.position) + [0.0, 0.0, 0.08], start.quaternion)
    plan = f.planner.plan_hand_line("right", goal, state, holding="ctb", force_max=150.0,
                                    tolerance=Tolerance(0.01, np.deg2rad(3.0)))
    assert plan.ok, plan.outcome
    [seg] = plan.segments
    assert seg.waypoint.motion == "lift" and seg.waypoint.cartesian and not seg.waypoint.compliant
    outcome, _ = f.execute(plan)
    assert outcome.ok, outcome
    end = f.planner.site_pose("right", f.robot.joint_state())
    assert np.asarray(end.position) - np.asarray(start.position) == pytest.approx([0.0, 0.0, 0.08], abs=0.01)
    assert stiffness and min(stiffness) == 1.0, stiffness  # a contact motion would have run it soft


def test_a_hand_line_the_arm_cannot_follow_is_refused_with_nothing_planned() -> None:
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    state = f.robot.joint_state()
    start = f.planner.site_pose("right", state)
    goal = Pose(np.asarray(start.position) + [0.0, 0.0, -0.3], start.quaternion)  # down to the shelf and below
    plan = f.planner.plan_hand_line("right", goal, state, holding="ctb", force_max=150.0,
                                    tolerance=Tolerance(0.01, np.deg2rad(3.0)))
    assert not plan.ok and not plan.segments, plan.outcome
    assert plan.outcome.reason in (Reason.COLLISION, Reason.NO_IK, Reason.NO_PLAN), plan.outcome


def test_a_replanned_lift_goes_to_the_first_plans_end_not_further() -> None:
    # the loaded arm stopped 5 cm short: the next plan starts there and ends where the first did
    palm = {"z": 1.2}
    goals: list[np.ndarray] = []

    def plan_hand_line(side: str, goal: Pose, state: object, **kw: object) -> Plan:
        goals.append(np.asarray(goal.position, dtype=float))
        ok = len(goals) > 1
        return Plan(Outcome("plan", Reason.SUCCESS if ok else Reason.NO_IK, "", "ctb", "hand_line"), "ctb",
                    "hand_line", "right")

    planner = SimpleNamespace(site_pose=lambda side, state: Pose(np.array([1.5, 0.0, palm["z"]]),
                                                                np.array([1.0, 0.0, 0.0, 0.0])),
                              plan_hand_line=plan_hand_line)
    services = SimpleNamespace(planner=planner, robot=SimpleNamespace(joint_state=lambda: None),
                               scene=SimpleNamespace(instances=lambda: {}))
    spec = BlockSpec("lifting")
    spec.add("lift", "plan_hand_line", step="lift", offset=[0.0, 0.0, 0.15], holding="ctb")
    spec.connect("self.start", "lift.start")
    spec.connect("lift.failed", "lift.start")
    spec.connect("lift.done", "self.succeeded")
    clock = ManualClock(0.0)
    eng = Engine(build(spec, "lifting", REGISTRY), clock, services=services, memory=StepMemory())
    eng.start()
    for _ in range(20):
        if eng.finished:
            break
        eng.tick()
        palm["z"] = 1.3  # where the first try left the hand
        clock.advance(0.05)
    assert eng.outcome == "succeeded" and len(goals) == 2, (eng.outcome, goals)
    assert goals[1] == pytest.approx(goals[0]) and goals[0][2] == pytest.approx(1.35), goals
