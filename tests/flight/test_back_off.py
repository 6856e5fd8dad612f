"""Backing off a grasp the check refused: the mission's own steps hook the front handle, and the
bag is then seen 3 cm higher, the handle in the palm (as a grasp that closed on it wrong
leaves it): the grasp planned again from
there starts in contact and fails. Backed off, the hand is open and where its approach began,
the bag back as it lay, and the grasp plans again."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flight.robot.interface import Pose
from tests.flight.task_rig import HOOK_STEPS, TaskRig, payload
from tests.planning.flight_world import TEMPLATE_OF, PlanningWorldFixture

REPLAN = ("replan", "plan_step", {"step": "grasp", "object": "ctb", "waypoint_set": "front_handle_right", "last": 1})


@pytest.fixture(scope="module")
def hooked() -> TaskRig:
    world = PlanningWorldFixture()
    world.go_to_station()
    world.place_from_truth("ctb", "restraint")
    rig = TaskRig(world)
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
