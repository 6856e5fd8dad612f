"""How tall a bag is, by looking: its template (the frame by its front handle, whatever its size)
over the shelf the map gives: a single CTB is tall enough to hang from both hands, a half CTB not."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.robot.sim.world_spec import BAG_SIZES, BagSpec, WorldSpec
from flight.slots import load_slots
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture


def _rig(size: str) -> TaskRig:
    world = PlanningWorldFixture(spec=WorldSpec(bag=BagSpec(size=size)))
    world.place_from_truth("ctb")
    rig = TaskRig(world)
    rig.services.slots.update(load_slots())
    return rig


@pytest.mark.parametrize("size, verdict", [("single", "tall"), ("half", "short")])
def test_a_bag_is_as_tall_as_it_stands_over_its_shelf(size: str, verdict: str) -> None:
    rig = _rig(size)
    outcome, events = rig.run(("height", "check_bag_height", {"slot": "lower-middle"}),
                              ends={"tall": "succeeded", "short": "failed"})
    end = payload(events, "height", verdict)
    assert end["height_m"] == pytest.approx(2 * BAG_SIZES[size][2], abs=0.01), end


def test_a_bag_out_of_sight_is_waited_for() -> None:
    """Perception took the template out of the scene (a hand over the markers): the check waits
    for it, then measures; never seen again, it fails no_template."""
    rig = _rig("half")
    template = rig.world.scene.get("ctb")
    rig.world.scene.on_remove(SimpleNamespace(object="ctb"))

    def back(events: list) -> None:
        if rig.world.clock.now() > 2.0 and "ctb" not in rig.world.scene:
            rig.world.scene.on_upsert(SimpleNamespace(object="ctb", template=template.template.name,
                                                      pose=template.placed_pose, stamp=rig.world.clock.now()))

    outcome, events = rig.run(("height", "check_bag_height", {"slot": "lower-middle"}), on_tick=back,
                              ends={"tall": "succeeded", "short": "failed"})
    assert payload(events, "height", "short")["height_m"] == pytest.approx(0.24, abs=0.01)
    rig.world.scene.on_remove(SimpleNamespace(object="ctb"))
    outcome, events = rig.run(("height", "check_bag_height", {"slot": "lower-middle", "wait_s": 1.0}),
                              ends={"tall": "succeeded"})
    assert payload(events, "height", "failed")["reason"] == "no_template"


def test_a_slot_the_map_does_not_have_is_refused_by_name() -> None:
    rig = _rig("single")
    outcome, events = rig.run(("height", "check_bag_height", {"slot": "attic"}), ends={"tall": "succeeded"})
    end = payload(events, "height", "failed")
    assert outcome == "failed" and end["reason"] == "bad_params" and "attic" in end["detail"], end
