"""The rack map's one reader: the boxes, slots and stations of ops/map.yaml as the planner, the
simulated rack, the ground's click surfaces, the robot's slots and its stations all take them,
and a broken map refused naming the file, the field and the rule."""

from __future__ import annotations

import ast
import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from shared.rack_map import MAP_FILE, RACK_ONE, MapError, box_name, load_rack_map, parse_rack_map, slot_name, split_slot

ROOT = Path(__file__).resolve().parents[2]
DOC = yaml.safe_load(MAP_FILE.read_text())


def test_every_user_of_the_map_sees_the_same_boxes_slots_and_stations() -> None:
    from flight.planning.world import load_map
    from flight.slots import load_slots
    from flight.stations import load_stations
    from ground.web.geometry import load_surfaces

    rack = load_rack_map()
    names = [b.name for b in rack.boxes]
    assert names[0] == "rack_left_wall" and len(names) == len(DOC["boxes"]) * len(DOC["racks"])
    shelf = next(b for b in rack.boxes if b.name == "rack_shelf")
    assert shelf.size == (1.01, 2.64, 0.03) and shelf.position == (2.205, 0.0, 0.985)
    planner, surfaces = load_map(), load_surfaces()
    assert [b.name for b in planner] == names == [s.name for s in surfaces]
    np.testing.assert_allclose(planner[5].half_size, np.asarray(shelf.size) / 2)
    np.testing.assert_allclose(surfaces[5].centre, shelf.position)
    assert set(load_slots()) == set(rack.slots) == {slot_name(r, s) for r in DOC["racks"] for s in DOC["slots"]}
    assert load_slots()["upper-left"].position == pytest.approx(rack.slots["upper-left"].position)
    front = load_stations()["rack_front"]  # joints and both arms' postures, flattened
    assert front["carriage_x"] == 1.35 and front["r_joint3"] == -2.224 and front["l_joint4"] == 1.5708


def test_every_rack_is_the_layout_at_its_pose_and_its_names_say_which_rack() -> None:
    rack = load_rack_map()
    assert list(rack.racks) == [RACK_ONE, "rack2"] and rack.layout_slots == tuple(DOC["slots"])
    pose = rack.racks["rack2"]
    # rack one keeps the layout's names and places; rack two's are prefixed and moved by its pose
    assert rack.slots["lower-middle"].position == tuple(DOC["slots"]["lower-middle"]["position"])
    two = rack.slots["rack2-lower-middle"]
    assert (two.rack, two.layout) == ("rack2", "lower-middle")
    assert two.position == pytest.approx(pose.apply(DOC["slots"]["lower-middle"]["position"]))
    assert two.yaw_deg == pytest.approx(180.0 + pose.yaw_deg)
    # the second rack stands a few metres off, facing the way its pose turns it: its bays open
    # towards +y (yaw -90: the layout's -x, out of the bays, becomes +y)
    assert 2.0 < np.hypot(*np.subtract(two.position[:2], rack.slots["lower-middle"].position[:2])) < 4.0
    assert pose.apply([1.0, 0.0, 0.5]) == pytest.approx((pose.position[0], pose.position[1] - 1.0, 0.5))
    shelf = next(b for b in rack.boxes if b.name == box_name("rack2", "rack_shelf"))
    assert shelf.name == "rack2/rack_shelf" and shelf.rack == "rack2" and shelf.rpy_deg[2] == pytest.approx(-90.0)
    assert shelf.position == pytest.approx(pose.apply([2.205, 0.0, 0.985]))
    # one naming scheme, both ways
    assert split_slot("rack2-upper-left", rack.racks) == ("rack2", "upper-left")
    assert split_slot("upper-left", rack.racks) == (RACK_ONE, "upper-left")
    assert slot_name(RACK_ONE, "upper-left") == "upper-left"
    # the racks do not overlap: no box of one has its centre inside the other's footprint
    one = [b for b in rack.boxes if b.rack == RACK_ONE]
    lo = np.min([np.subtract(b.position, np.divide(b.size, 2)) for b in one], axis=0)
    hi = np.max([np.add(b.position, np.divide(b.size, 2)) for b in one], axis=0)
    assert not any(np.all((lo[:2] <= b.position[:2]) & (b.position[:2] <= hi[:2])) for b in rack.boxes if b.rack != RACK_ONE)


def _broken(path: str, value: object) -> dict:
    doc = copy.deepcopy(DOC)
    *head, last = path.split(".")
    node = doc
    for key in head:
        node = node[int(key)] if isinstance(node, list) else node[key]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return doc


@pytest.mark.parametrize(("path", "value", "where", "words"), [
    ("frame", "map", "frame", "must be one of odom"),
    ("boxes", [], "boxes", "non-empty list"),
    ("boxes.2.size", [0.86, 0.0, 1.28], "boxes[2].size[1]", "must be > 0 m, got 0"),
    ("boxes.2.size", [0.86, 1.28], "boxes[2].size", "list of 3 numbers"),
    ("boxes.0.pose", {"position": [1, 2, "x"]}, "boxes[0].pose.position[2]", "finite number"),
    ("boxes.0.pose", {"position": [1, 2, 3], "rpy_deg": [0, 0, 400]}, "boxes[0].pose.rpy_deg[2]",
     "in [-360, 360] deg"),
    ("slots.lower-left", {"position": [1, 2]}, "slots.lower-left", "{position: [x, y, z], yaw_deg"),
    ("slots.lower-left", {"position": [1, 2, float("nan")], "yaw_deg": 0}, "slots.lower-left.position[2]",
     "finite number"),
    ("slots.upper-right", {"position": [1, 2, 3], "yaw_deg": "left"}, "slots.upper-right.yaw_deg",
     "in [-360, 360] deg"),
    ("slots", {}, "slots", "must map slot names"),
    ("stations.rack_front.joints.waist", "up", "stations.rack_front.joints.waist", "finite number"),
    ("stations.pull_out.arms", {"right": {"r_joint0": None}}, "stations.pull_out.arms.right.r_joint0",
     "finite number"),
    ("racks.rack2", {"position": [1.0], "yaw_deg": 0}, "racks.rack2.position", "list of 2 numbers"),
    ("racks.rack2", {"position": [1.0, 2.0], "yaw_deg": 720}, "racks.rack2.yaw_deg", "in [-360, 360] deg"),
    ("racks.rack2", {"position": [1.0, 2.0]}, "racks.rack2.yaw_deg", "required"),
    ("racks.rack1", {"position": [0.5, 0.0], "yaw_deg": 0}, "racks", "must start with rack1"),
    ("racks", {"rack2": {"position": [0, 0], "yaw_deg": 0}}, "racks", "must start with rack1"),
    ("racks.rack-2", {"position": [1.0, 2.0], "yaw_deg": 0}, "racks.rack-2", "a rack's name is a word"),
    ("slots.rack2-lower-left", {"position": [1, 2, 3], "yaw_deg": 0}, "slots.rack2-lower-left",
     "may not start with a rack's name"),
])
def test_a_broken_map_names_the_file_the_field_and_the_rule(path: str, value: object, where: str,
                                                             words: str) -> None:
    with pytest.raises(MapError) as info:
        parse_rack_map(_broken(path, value), "my-map.yaml")
    assert info.value.source == "my-map.yaml" and info.value.where == where, str(info.value)
    assert words in info.value.problem, str(info.value)


def test_an_unreadable_map_names_its_file(tmp_path: Path) -> None:
    path = tmp_path / "map.yaml"
    path.write_text("boxes: [")
    with pytest.raises(MapError, match=r"map.yaml: file: not valid YAML"):
        load_rack_map(path)
    with pytest.raises(MapError, match=r"file: cannot read"):
        load_rack_map(tmp_path / "none.yaml")


def test_nothing_else_reads_the_map_file_itself() -> None:
    """The one reader: no other module opens ops/map.yaml (by name) with its own YAML parse."""
    offenders = []
    for folder in ("flight", "ground", "scenarios", "shared", "link_emulator"):
        for path in (ROOT / folder).rglob("*.py"):
            if path == ROOT / "shared" / "rack_map.py":
                continue
            text = path.read_text()
            if "map.yaml" not in text:
                continue
            tree = ast.parse(text)
            texts = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
            parses = any(isinstance(n, ast.Attribute) and n.attr in ("safe_load", "compose") for n in ast.walk(tree))
            if parses and any(t == "map.yaml" for t in texts):
                offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []
