"""The rack's slots as the map says: where the robot stands and looks first."""

from __future__ import annotations

from pathlib import Path

import pytest

import flight.task_library  # noqa: F401  (registers the robot Tasks)
from flight.slots import load_slots
from flight.taskforce import REGISTRY, BlockSpec, Param, build
from flight.taskforce.block import DefinitionError

MAP = Path(__file__).resolve().parents[2] / "ops" / "map.yaml"


def test_the_map_names_the_slots_with_frames_facing_out_of_the_rack() -> None:
    slots = load_slots(MAP)
    middle = slots["lower-middle"]
    assert middle.position == pytest.approx([1.85, 0.0, 1.0])
    # +x of a slot points out of the rack, towards the robot (-x of odom)
    w, x, y, z = middle.quaternion
    assert abs(w) == pytest.approx(0.0, abs=1e-9) and abs(z) == pytest.approx(1.0)


def test_a_block_parameter_reaches_into_a_steps_nested_params() -> None:
    spec = BlockSpec("outer", params=(Param("slot", str, "lower-middle"), Param("bag", str, "ctb")))
    spec.add("go", "supervised_step", execute_type="move_near_object",
             execute_params={"station": "rack_front", "slot": "$slot", "stand_off": [0.5, -0.25, 180.0]})
    spec.add("look", "wait_for_templates", objects=["restraint", "$bag"])  # into a list, too
    block = build(spec, "outer", REGISTRY, {"slot": "upper-left", "bag": "bag_upper_left"})
    assert block.children["go"].children["execute"].p["slot"] == "upper-left"
    assert block.children["look"].p["objects"] == ["restraint", "bag_upper_left"]
    bad = BlockSpec("outer")
    bad.add("go", "supervised_step", execute_type="move_near_object", execute_params={"slot": "$nothing"})
    with pytest.raises(DefinitionError, match="names no parameter"):
        build(bad, "outer", REGISTRY)


def test_the_maps_slots_are_the_simulated_racks_bays_as_built() -> None:
    # the map is what the robot believes, the simulated rack what is there (drawn off the map by a
    # few cm per trial): undisturbed, each slot of the one is a bay of the other
    from flight.robot.sim.world_spec import RACK_FRONT_X, RACKS, SLOTS

    slots = load_slots(MAP)
    assert set(slots) == set(SLOTS)
    for name, bay in SLOTS.items():  # each rack's bays, its layout's, where the map stands that rack
        assert slots[name].position == pytest.approx(RACKS[bay.rack].apply([RACK_FRONT_X, bay.y, bay.shelf_top])), name
