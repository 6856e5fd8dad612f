"""Template files, the planning scene over the TopicBus, and operator offsets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from flight.geometry import pose_from_rpy_deg
from flight.affordance.scene import OffsetRejected, PlacementRejected, PlanningScene
from flight.affordance.template import LIBRARY_DIR, TemplateError, TemplateLibrary, load_template, parse_template
from flight.perception.messages import TemplatePlacement
from flight.robot.interface import HandPreset
from flight.topics import TopicBus


def _doc(name: str = "ctb") -> dict:
    return yaml.safe_load((LIBRARY_DIR / f"{name}.yaml").read_text())


def test_library_has_the_bag_and_buckle_sets() -> None:
    lib = TemplateLibrary()
    assert {"ctb", "restraint_buckle"} <= set(lib.names())
    ctb = lib.get("ctb")
    assert {"front_handle_right", "front_handle_left", "side_handle_left"} <= set(ctb.waypoint_sets)
    assert ctb.waypoint_set("front_handle_right").side == "right"
    assert ctb.waypoint_set("front_handle_left").side == "left"
    press = lib.get("restraint_buckle").waypoint_set("press_button")
    assert all(w.site == "r_point" and w.hand is HandPreset.POINT for w in press.waypoints)
    assert [w.motion for w in press.waypoints] == ["free", "approach", "retreat"]
    assert press.waypoints[1].wrench is not None and press.waypoints[1].wrench.force_min > 0


def test_a_new_object_needs_only_a_new_file(tmp_path: Path) -> None:
    doc = {
        "name": "handrail",
        "collision": [{"name": "bar", "shape": "cylinder", "radius": 0.015, "length": 0.5}],
        "waypoint_sets": {
            "grab": {"waypoints": [{"name": "pre", "site": "l_palm", "position": [0.1, 0, 0], "rpy_deg": [0, -90, 0],
                                    "hand": "open", "motion": "free"}]}
        },
    }
    (tmp_path / "handrail.yaml").write_text(yaml.safe_dump(doc))
    lib = TemplateLibrary(tmp_path)
    assert lib.get("handrail").waypoint_set("grab").side == "left"
    assert lib.get("handrail").collision[0].size == (0.015, 0.25)


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][0].update(hand="fist"), "hand"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][0].update(motion="jump"), "motion"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][0].update(site="r_elbow"), "site"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][0].update(speed=3), r"waypoints\[0\]\.speed: unknown field"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(site="l_palm"), "one hand"),
        (lambda d: d["collision"][0].update(extents=[0.2, -1, 0.3]), "extents"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(wrench={"force_min": 9, "force_max": 3}), "wrench"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][0].pop("position"), r"waypoints\[0\]\.position: required"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(effort=1.5), r"\.effort"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(effort=0), r"\.effort"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(effort="soft"), r"\.effort"),
        (lambda d: d["waypoint_sets"]["front_handle_right"]["waypoints"][1].update(effort=True), r"\.effort"),
    ],
)
def test_bad_template_fields_are_named(edit, where: str) -> None:
    doc = _doc()
    edit(doc)
    with pytest.raises(TemplateError, match=where):
        parse_template(doc, source="ctb.yaml")


def test_grip_effort_is_read_per_waypoint_and_defaults_to_full() -> None:
    doc = _doc()
    wps = doc["waypoint_sets"]["front_handle_right"]["waypoints"]
    wps[1]["effort"] = 0.35
    wps[0].pop("effort", None)
    parsed = parse_template(doc, source="ctb.yaml").waypoint_set("front_handle_right").waypoints
    assert parsed[0].effort == 1.0
    assert parsed[1].effort == pytest.approx(0.35)


def test_file_name_must_match(tmp_path: Path) -> None:
    (tmp_path / "other.yaml").write_text(yaml.safe_dump(_doc()))
    with pytest.raises(TemplateError, match="file's name"):
        load_template(tmp_path / "other.yaml")


def test_a_broken_template_file_is_named_with_its_field_and_rule(tmp_path: Path) -> None:
    doc = _doc()
    doc["waypoint_sets"]["front_handle_right"]["waypoints"][1]["effort"] = 1.5
    path = tmp_path / "ctb.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(TemplateError) as refused:
        load_template(path)
    assert str(refused.value) == (f"{path}: waypoint_sets.front_handle_right.waypoints[1].effort: "
                                  "must be in (0, 1], got 1.5")
    path.write_text("name: [ctb")
    with pytest.raises(TemplateError, match=rf"{path}: file: not valid YAML"):
        load_template(path)


def _scene_on_bus() -> tuple[PlanningScene, TopicBus]:
    bus = TopicBus()
    return PlanningScene(TemplateLibrary(), bus), bus


def test_scene_follows_the_bus_and_keeps_offsets() -> None:
    scene, bus = _scene_on_bus()
    pose = pose_from_rpy_deg([2.175, 0.0, 1.21], [0, 0, 180])
    bus.publish("scene/upsert", TemplatePlacement("ctb", "ctb", pose, 1.0))
    assert "ctb" in scene and scene.get("ctb").template.name == "ctb"
    v = scene.version
    inst = scene.set_offset("ctb", (0.0, 0.0, -0.02), (0, 0, 5))
    assert scene.version > v
    np.testing.assert_allclose(inst.pose.position, pose.position + [0, 0, -0.02])
    # perception re-places the bag: the operator's correction stays
    moved = pose_from_rpy_deg([2.18, 0.01, 1.21], [0, 0, 180])
    bus.publish("scene/upsert", TemplatePlacement("ctb", "ctb", moved, 2.0))
    np.testing.assert_allclose(scene.get("ctb").pose.position, moved.position + [0, 0, -0.02])
    scene.adjust("ctb", (0.01, 0, 0))
    np.testing.assert_allclose(scene.offset("ctb").translation, [0.01, 0, -0.02], atol=1e-12)
    bus.publish("scene/remove", "ctb")
    assert "ctb" not in scene


@pytest.mark.parametrize("translation, rpy, what", [((0.0, 0.11, 0.0), (0, 0, 0), "cm"), ((0, 0, 0), (0, 25, 0), "deg")])
def test_out_of_range_offsets_are_refused_and_change_nothing(translation, rpy, what: str) -> None:
    scene, bus = _scene_on_bus()
    bus.publish("scene/upsert", TemplatePlacement("ctb", "ctb", pose_from_rpy_deg([2.175, 0, 1.21], [0, 0, 180]), 1.0))
    scene.set_offset("ctb", (0.0, 0.0, 0.01))
    before, version = scene.get("ctb"), scene.version
    with pytest.raises(OffsetRejected, match=what):
        scene.set_offset("ctb", translation, rpy)
    assert scene.version == version
    np.testing.assert_array_equal(scene.get("ctb").pose.position, before.pose.position)


def test_unknown_template_or_instance_is_a_clear_error() -> None:
    scene, bus = _scene_on_bus()
    drill = TemplatePlacement("drill", "drill", pose_from_rpy_deg([1, 0, 1], [0, 0, 0]), 0.0)
    bus.publish("scene/upsert", drill)  # the bus logs the subscriber's error; nothing is added
    assert "drill" not in scene and scene.version == 0
    with pytest.raises(KeyError, match="known"):
        scene.on_upsert(drill)
    with pytest.raises(KeyError, match="no template instance"):
        scene.set_offset("ctb", (0, 0, 0.01))


def test_the_operator_places_a_template_perception_has_not_found() -> None:
    scene, bus = _scene_on_bus()
    inst = scene.place("restraint", "restraint_buckle", [2.03, -0.20, 1.16], [0, 0, 180], 5.0)
    assert "restraint" in scene and inst.template.name == "restraint_buckle"
    np.testing.assert_allclose(scene.get("restraint").pose.position, [2.03, -0.20, 1.16])
    np.testing.assert_allclose(scene.get("restraint").pose.quaternion,
                               pose_from_rpy_deg([0, 0, 0], [0, 0, 180]).quaternion, atol=1e-12)
    # the marker comes into view: perception's placement replaces the operator's
    seen = pose_from_rpy_deg([2.03, -0.20, 1.13], [0, 0, 180])
    bus.publish("scene/upsert", TemplatePlacement("restraint", "restraint_buckle", seen, 6.0))
    np.testing.assert_allclose(scene.get("restraint").pose.position, seen.position)


@pytest.mark.parametrize("obj, template, position, rpy, what", [
    ("ctb", "ctb", [2.0, 0.0, 1.2], [0, 0, 0], "from perception: correct it with adjust"),
    ("restraint", "restraint_buckle", [2030.0, -200.0, 1160.0], [0, 0, 0], "beyond the 3 m"),
    ("restraint", "restraint_buckle", [2.0, float("nan"), 1.2], [0, 0, 0], "finite"),
    ("restraint", "restraint_buckle", [2.0, 0.0], [0, 0, 0], "need a position"),
    ("restraint", "drill", [2.0, 0.0, 1.2], [0, 0, 0], "known"),
])
def test_bad_placements_are_refused_and_change_nothing(obj, template, position, rpy, what: str) -> None:
    scene, bus = _scene_on_bus()
    bus.publish("scene/upsert", TemplatePlacement("ctb", "ctb", pose_from_rpy_deg([2.175, 0, 1.21], [0, 0, 180]), 1.0))
    before, version = scene.instances(), scene.version
    with pytest.raises(PlacementRejected, match=what):
        scene.place(obj, template, position, rpy, 2.0)
    assert scene.version == version and scene.instances() == before
