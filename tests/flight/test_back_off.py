"""Backing off a grasp: one the check refused, and one whose touch on arrival fell short.

A grasp the check refused: the mission's own steps hook the front handle, and the
bag is then seen 3 cm higher, the handle in the palm (as a grasp that closed on it wrong
leaves it): the grasp planned again from
there starts in contact and fails. Backed off, the hand is open and where its approach began,
the bag back as it lay, and the grasp plans again."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from flight.geometry import tilt_deg
from flight.robot.interface import HandPreset, Pose
from tests.flight.task_rig import HOOK_STEPS, TaskRig, payload, rig_at_rack
from tests.planning.flight_world import TEMPLATE_OF

REPLAN = ("replan", "plan_step", {"step": "grasp", "object": "ctb", "waypoint_set": "front_handle_right", "last": 1})


@pytest.fixture(scope="module")
def hooked() -> TaskRig:
    rig = rig_at_rack()
    world = rig.world
    rig.lay = world.oracle.object_pose("ctb").position.copy()  # type: ignore[attr-defined]  # before the hook
    outcome, events = rig.run(*HOOK_STEPS)
    assert outcome == "succeeded", events
    seen = world.oracle.template_pose("ctb")
    world.scene.on_upsert(SimpleNamespace(object="ctb", template=TEMPLATE_OF["ctb"], stamp=world.clock.now(),
                                          pose=Pose(seen.position + np.array([0.0, 0.0, 0.03]), seen.quaternion)))
    return rig


def test_a_grasp_backed_off_plans_again_from_clear_of_the_bag(hooked: TaskRig) -> None:
    rig = hooked
    outcome, events = rig.run(REPLAN)
    assert outcome == "failed" and "start in collision" in payload(events, "replan", "failed")["detail"], events
    (path,) = [p for p in rig.memory.contact_paths("grasp") if p.waypoint == "grasp"]
    outcome, events = rig.run(("back_off", "back_off_step", {"step": "grasp"}))
    assert outcome == "succeeded", events
    assert "backed off grasp" in payload(events, "back_off", "done")["detail"], events
    state = rig.world.robot.joint_state()
    q = np.array([state.get(n) for n in path.joints])
    assert np.max(np.abs(q - path.path[0])) < 0.03, (q, path.path[0])  # where the approach began
    assert sum(rig.world.robot.touch("right").values()) < 0.5, rig.world.robot.touch("right")
    lay = rig.lay  # type: ignore[attr-defined]
    assert np.linalg.norm(rig.world.oracle.object_pose("ctb").position - lay) < 0.02  # back as it lay (the press and the hook nudge it), not dragged
    outcome, events = rig.run(REPLAN)
    assert outcome == "succeeded", payload(events, "replan", "failed")
    outcome, events = rig.run(("again", "back_off_step", {"step": "grasp"}))  # on no contact path now
    assert outcome == "succeeded" and "nothing to back off" in payload(events, "again", "done")["detail"], events


def test_a_grasp_whose_touch_falls_short_opens_before_it_backs_out() -> None:
    """The hook closes on the bar but the executor's touch on arrival asks more than the pads feel
    (a hook can strain on the bar and touch no pad): backing out closed would drag the bag along
    the approach; the hand first opens as it came, then the arm goes back."""
    rig = rig_at_rack()
    world = rig.world
    outcome, events = rig.run(*HOOK_STEPS[:-1])  # tared, pressed, the grasp planned
    assert outcome == "succeeded", events
    plan = rig.memory.plan("grasp")
    assert plan is not None
    grasp = plan.segments[-1]
    assert grasp.waypoint.on_arrival is HandPreset.POWER and grasp.waypoint.touch is not None
    strict = replace(grasp.waypoint, touch=replace(grasp.waypoint.touch, min=500.0))
    plan.segments[-1] = replace(grasp, waypoint=strict)
    lay = world.oracle.object_pose("ctb").position.copy()
    outcome, events = rig.run(HOOK_STEPS[-1])
    failed = payload(events, "grasp", "failed")
    assert outcome == "failed" and "touch" in failed["detail"] and "backed out" in failed["detail"], failed
    state = world.robot.joint_state()
    q = np.array([state.get(n) for n in grasp.trajectory.joint_names])
    assert np.max(np.abs(q - grasp.trajectory.positions[0])) < 0.03  # back where the approach began
    bag = world.oracle.object_pose("ctb")
    assert abs(bag.position[2] - lay[2]) < 0.005 and tilt_deg(bag.quaternion) < 1.0, bag  # resting on its shelf, not lifted
    assert np.linalg.norm(bag.position - lay) < 0.03, bag  # where the hook's close drew it (2-4 cm), no further
    assert sum(world.robot.touch("right").values()) < 0.5, world.robot.touch("right")
