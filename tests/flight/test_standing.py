"""Standing places relative to the bag the robot sees: shifted or turned, the relation holds."""

from __future__ import annotations

import math
import re

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from flight.geometry import compose, inverse, pose_from
from flight.robot.description import CARRIAGE_Z_RANGE
from flight.robot.interface import Pose
from flight.task_library.standing import base_pose_near, heading_of, standing_height, turned_to

MISSION = Path(__file__).resolve().parents[2] / "flight" / "task_library" / "blocks" / "remove_ctb.yaml"

STAND_OFF = (0.825, -0.25, 180.0)  # the mission's: 0.825 m out of the bag's front, 0.25 m to its left


def _bag(x: float, y: float, yaw_deg: float) -> Pose:
    # the bag's +x points out of its front face, towards the robot (-x odom at yaw 0)
    return pose_from([x, y, 1.21], Rotation.from_euler("z", 180.0 + yaw_deg, degrees=True))


@pytest.mark.parametrize("dx,dy,dyaw", [(0, 0, 0), (0.03, -0.05, 8.0), (-0.03, 0.05, -8.0), (0.0, 0.87, 3.0)])
def test_the_bag_sits_where_the_stand_off_says_in_the_base_frame(dx: float, dy: float, dyaw: float) -> None:
    bag = _bag(2.175 + dx, dy, dyaw)
    joints = base_pose_near(bag, STAND_OFF)
    base = pose_from([joints["carriage_x"], joints["carriage_y"], 0.0], Rotation.from_euler("z", joints["carriage_yaw"]))
    bag_in_base = compose(inverse(base), bag)
    # seen from the base, every bag is where the nominal one is: 0.825 m ahead, 0.25 m right, facing it
    assert bag_in_base.position[:2] == pytest.approx([0.825, -0.25], abs=1e-9)
    yaw = Rotation.from_quat(np.roll(bag_in_base.quaternion, -1)).as_euler("xyz")[2]
    assert abs(math.remainder(yaw - math.pi, 2 * math.pi)) < 1e-9


def test_the_nominal_bag_gives_todays_standing_place() -> None:
    joints = base_pose_near(_bag(2.175, 0.0, 0.0), STAND_OFF)
    assert [joints["carriage_x"], joints["carriage_y"], joints["carriage_yaw"]] == pytest.approx([1.35, 0.25, 0.0])


def test_an_object_on_its_side_has_no_standing_place() -> None:
    lying = pose_from([2.0, 0.0, 1.0], Rotation.from_euler("y", 80, degrees=True))
    with pytest.raises(ValueError, match="off the floor plane"):
        base_pose_near(lying, STAND_OFF)


@pytest.mark.parametrize("dyaw", [6.2, -8.0, 0.0])
def test_a_turned_bag_is_squared_to_its_slot_about_the_hooked_bar(dyaw: float) -> None:
    # the carry's standing place is the one by the bag turned about its front bar to face the
    # way its slot does: the base, the arm held, turns the bag with it; the bar stays put
    bag = _bag(2.175, 0.87, dyaw)
    bar = [0.17, 0.0]
    squared = turned_to(bag, math.pi, bar)
    assert abs(math.remainder(heading_of(squared) - math.pi, 2 * math.pi)) < 1e-9
    bar_before = compose(bag, pose_from([*bar, 0.0], Rotation.identity())).position
    bar_after = compose(squared, pose_from([*bar, 0.0], Rotation.identity())).position
    assert bar_after == pytest.approx(bar_before, abs=1e-9)
    # the centre moved on the circle about the bar (a turned bag's does; a square one's not)
    moved = float(np.linalg.norm(squared.position - bag.position))
    assert moved == pytest.approx(2 * 0.17 * abs(math.sin(math.radians(dyaw) / 2)), abs=1e-9)
    # the base placed by the squared bag holds it, as planned, squared to the slot
    joints = base_pose_near(squared, STAND_OFF)
    assert joints["carriage_yaw"] == pytest.approx(0.0, abs=1e-9)


def _mission_reach_tops() -> dict[str, float]:
    """The reach_top_m of each standing place of the remove-ctb mission file and of the Block it
    takes a bag in both hands with."""
    tops = {}
    for path in (MISSION, MISSION.with_name("take_in_both_hands.yaml")):
        doc = yaml.safe_load(path.read_text())
        tops.update({name: child["params"]["execute_params"]["reach_top_m"] for name, child in doc["children"].items()
                     if "reach_top_m" in (child.get("params") or {}).get("execute_params", {})})
    return tops


def test_the_carriage_lifts_to_a_bag_on_the_upper_shelf_and_stays_down_for_the_lower() -> None:
    tops = _mission_reach_tops()
    under = {"approach_under", "right_under", "look_under"}  # drawing a bag out from under a low top
    pair = {"back_out", "approach_pair", "pull_pair", "carry_pair"}  # a bag over one arm's payload, in both hands
    assert set(tops) == {"move_to_rack", "approach", "pull_bag", "carry_clear", "approach_again", "release_under"} | under | pair
    by_bag = tops["approach"]
    assert {tops["pull_bag"], tops["carry_clear"], tops["approach_again"]} | {tops[step] for step in pair} == {by_bag}
    # from below, a single CTB on the upper shelf is worked from the height the robot looks into
    # an upper slot from (its markers in view); the release lowers the carriage along the index
    single_upper = pose_from([2.175, 0.0, 1.83 + 0.21], Rotation.from_euler("z", 180, degrees=True))
    look = standing_height(pose_from([1.85, 0.0, 1.83], Rotation.from_euler("z", 180, degrees=True)), tops["move_to_rack"])
    for step in under:
        assert standing_height(single_upper, tops[step]) == pytest.approx(look, abs=1e-9)
    assert standing_height(single_upper, tops["release_under"]) == pytest.approx(look - 0.049, abs=1e-9)
    # the templates' frames as perception places them: a single CTB's 0.21 m over its shelf, a
    # half one's 0.03 m (its markers keep their place by the handle); a few mm of estimate error
    for shelf in (1.0, 1.83):
        for frame_over_shelf in (0.21, 0.03):
            for err in (-0.005, 0.0, 0.005):
                height = shelf + frame_over_shelf + err
                bag = pose_from([2.175, 0.0, height], Rotation.from_euler("z", 180, degrees=True))
                z = base_pose_near(bag, STAND_OFF, by_bag)["carriage_z"]
                if shelf == 1.0:
                    assert z == 0.0  # the lower shelf: where the robot stood before the carriage could lift
                else:
                    # the bag's frame as far over the lowered robot's reach as the lower single one's
                    assert z == pytest.approx(height - by_bag, abs=1e-9) and z > 0.6
    # the first look, by the slot's frame (on its shelf's top): down for the lower shelf; for the
    # upper one at the height a half CTB is worked from (the head below the rack top's line)
    half_upper = pose_from([2.175, 0.0, 1.83 + 0.03], Rotation.from_euler("z", 180, degrees=True))
    for shelf, lift in ((1.0, 0.0), (1.83, standing_height(half_upper, by_bag))):
        slot = pose_from([1.85, 0.0, shelf], Rotation.from_euler("z", 180, degrees=True))
        assert standing_height(slot, tops["move_to_rack"]) == pytest.approx(lift, abs=1e-9)
    # the slide's range bounds it; without a reach the carriage keeps the station's height
    assert standing_height(pose_from([2.0, 0.0, 3.5], Rotation.identity()), by_bag) == CARRIAGE_Z_RANGE[1]
    assert "carriage_z" not in base_pose_near(_bag(2.175, 0.0, 0.0), STAND_OFF)


@pytest.mark.parametrize("task,params,named", [
    ("move_near_object", {"station": "rack_front", "object": "ctb", "stand_off": [0.8, -0.25]}, "stand_off"),
    ("move_near_object", {"station": "rack_front", "object": "ctb", "stand_off": [0.8, -0.25, "x"]}, "stand_off[2]"),
    ("move_near_object", {"station": "rack_front", "object": "ctb", "stand_off": [0.8, 0, 0], "turn_about": [0.17]},
     "turn_about"),
    ("carry_to_slot", {"station": "carry_clear", "slot": "lower-right", "hand_at": [0.45, float("nan")],
                       "template": "ctb", "waypoint_set": "stow_front_handle_right", "waypoint": "carry"}, "hand_at[1]"),
    ("plan_hand_line", {"step": "lift", "offset": [0.0, 0.0, 0.5], "holding": "ctb"}, "offset[2]"),
    ("verify_seated", {"slot": "lower-right", "depth_m": [0.15]}, "depth_m"),
])
def test_a_list_param_of_the_wrong_length_or_value_is_refused_when_the_task_is_built(
        task: str, params: dict, named: str) -> None:
    """Refused when the Block is built (before anything runs), naming the element, not found mid-mission."""
    from flight.taskforce.registry import REGISTRY, discover

    discover("flight.task_library")
    base, _, index = named.partition("[")
    with pytest.raises(ValueError, match=re.escape(f"parameter {base!r}" + (f"[{index}" if index else ""))):
        REGISTRY.lookup(task)(**params)
