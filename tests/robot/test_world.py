"""The scene compiles with the contract's names, rests still, and places markers from the dictionary."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from flight.perception.dictionary import DictionaryError
from flight.robot.sim import model as robot_model
from flight.robot.sim.world import OPS_DIR, build_world

CONTRACT_JOINTS = (
    ["carriage_x", "carriage_y", "carriage_z", "carriage_yaw", "waist", "neck_0", "neck_1", "neck_2"]
    + [f"r_{s}" for s in ("joint0", "joint1", "joint2", "joint3", "joint4", "wrist_pitch", "wrist_yaw")]
    + [f"l_{s}" for s in ("joint0", "joint1", "joint2", "joint3", "joint4", "wrist_pitch", "wrist_yaw")]
    + [f"r_{s}" for s in ("thumb_0", "thumb_1", "thumb_2", "thumb_3", "index_0", "index_1", "index_2",
                          "middle_0", "middle_1", "middle_2", "ring_0", "little_0")]
    + [f"l_{s}" for s in ("thumb_0", "thumb_1", "thumb_2", "thumb_3", "index_0", "index_1", "index_2",
                          "middle_0", "middle_1", "middle_2", "ring_0", "little_0")]
)


def test_robot_names_follow_the_contract(rig) -> None:
    assert rig.robot.joint_names() == tuple(CONTRACT_JOINTS)
    m = rig.sim.model
    for site in robot_model.ROBOT_SITES:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, site
    assert rig.robot.camera_names() == ("head_left", "head_right")
    assert set(rig.robot.touch("right")) == {"palm", "thumb", "index", "middle", "ring", "little"}
    d = rig.sim.data
    left, right = (d.cam_xpos[m.camera(c).id] for c in ("head_left", "head_right"))
    assert np.linalg.norm(left - right) == pytest.approx(0.0977, abs=1e-4)


def test_robot_mjcf_is_one_root_body_for_pinocchio(tmp_path: Path) -> None:
    import pinocchio as pin

    xml = robot_model.robot_mjcf()
    root = ET.fromstring(xml)
    assert root.find("compiler").get("angle") == "radian"
    bodies = root.find("worldbody").findall("body")
    assert [b.get("name") for b in bodies] == ["carriage"]
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.nq == 46  # 4 carriage joints, waist, 3 neck, 2 x 7 arm, 2 x 12 hand
    path = tmp_path / "robot.xml"
    path.write_text(xml)
    pm = pin.buildModelFromMJCF(str(path))
    assert pm.nq == 46
    # arm segment lengths: shoulder centre -> elbow -> wrist, 0.36 m each
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    sh, el, wr = (d.xpos[m.body(b).id] for b in ("r_link2", "r_link3", "r_link5"))
    assert np.linalg.norm(el - sh) == pytest.approx(0.36, abs=1e-6)
    assert np.linalg.norm(wr - el) == pytest.approx(0.36, abs=1e-6)


def test_scene_rests_still_for_ten_seconds(rig) -> None:
    m, d = rig.sim.model, rig.sim.data
    tracked = [m.body(b).id for b in ("ctb", "restraint", "buckle_button", "r_hand", "l_hand", "head")]
    start = d.xpos[tracked].copy()
    rig.robot.advance(10.0)
    rig.sim.sync_kinematics()
    drift = np.linalg.norm(d.xpos[tracked] - start, axis=1)
    assert drift.max() < 1e-3, dict(zip(("ctb", "restraint", "button", "r_hand", "l_hand", "head"), drift))
    assert rig.oracle.strap_latched() and not rig.oracle.strap_released()


def test_markers_sit_where_the_dictionary_says(rig) -> None:
    doc = yaml.safe_load((OPS_DIR / "objects.yaml").read_text())
    for obj, entry in doc["objects"].items():
        if obj not in rig.oracle.object_names():  # another slot's bag: not in the nominal world
            assert not any(mk["id"] in rig.sim.world.marker_geom for mk in entry["markers"]), obj
            continue
        true_obj = rig.oracle.object_pose(obj)
        r_obj = Rotation.from_quat(np.roll(true_obj.quaternion, -1))
        for mk in entry["markers"]:
            pose = rig.oracle.marker_pose(mk["id"])
            r_m = Rotation.from_quat(np.roll(pose.quaternion, -1))
            oim = mk["object_in_marker"]
            predicted = pose.position + r_m.apply(oim["position"])
            assert np.linalg.norm(predicted - true_obj.position) < 1e-6
            r_pred = r_m * Rotation.from_euler("xyz", oim["rpy_deg"], degrees=True)
            assert (r_pred.inv() * r_obj).magnitude() < 1e-6
            # the marker faces out of its object's front (rack one's: the robot, -x odom)
            assert r_m.apply([0, 0, 1]) @ r_obj.apply([1.0, 0, 0]) > 0.99
            if obj in ("ctb", "restraint"):
                assert r_m.apply([0, 0, 1]) @ np.array([-1.0, 0, 0]) > 0.99


def test_the_other_slots_bags_carry_their_slots_markers_where_the_truth_says() -> None:
    from flight.robot.sim.oracle import WorldOracle
    from flight.robot.sim.physics import Simulation
    from flight.robot.sim.world import other_bag_object
    from flight.robot.sim.world_spec import BagSpec, WorldSpec

    spec = WorldSpec(bag=BagSpec(slot="upper-middle", size="half"),
                     others={"lower-left": "single", "lower-right": "half", "upper-left": "box", "lower-middle": "empty"})
    sim = Simulation(build_world(spec=spec))
    try:
        oracle = WorldOracle(sim)
        doc = yaml.safe_load((OPS_DIR / "objects.yaml").read_text())
        bags = oracle.slot_bags()
        assert set(bags) == {"upper-middle", "lower-left", "lower-right"}  # a box is no bag
        printed = {other_bag_object(s) for s in ("lower-left", "lower-right")}
        for slot, true in bags.items():
            obj = "ctb" if slot == "upper-middle" else other_bag_object(slot)
            for mk in doc["objects"][obj]["markers"]:
                pose = oracle.marker_pose(mk["id"])
                predicted = pose.position + Rotation.from_quat(np.roll(pose.quaternion, -1)).apply(
                    mk["object_in_marker"]["position"])
                assert np.linalg.norm(predicted - np.asarray(true)) < 1e-6, (slot, mk["id"])
        for obj, entry in doc["objects"].items():  # the slots without a bag print no bag markers
            if obj.startswith("bag_") and obj not in printed:
                assert not any(mk["id"] in sim.world.marker_geom for mk in entry["markers"]), obj
    finally:
        sim.close()


def test_rack_is_built_from_the_map(rig) -> None:
    doc = yaml.safe_load((OPS_DIR / "map.yaml").read_text())
    m = rig.sim.model
    for box in doc["boxes"]:
        g = m.geom(box["name"])
        assert np.allclose(m.geom_pos[g.id], box["pose"]["position"])
        assert np.allclose(2 * m.geom_size[g.id], box["size"])


def test_bad_object_dictionary_is_rejected(tmp_path: Path) -> None:
    bad = tmp_path / "objects.yaml"
    bad.write_text("aruco_dictionary: DICT_4X4_50\nobjects:\n  ctb:\n    markers:\n      - {id: 7, size: 0.06}\n")
    with pytest.raises(DictionaryError, match="objects.ctb.template: required") as err:  # the file's own parser names the field
        build_world(objects_yaml=bad)
    assert err.value.source == str(bad)
    bad.write_text("aruco_dictionary: DICT_4X4_50\nobjects:\n  ctb: null\n")
    with pytest.raises(DictionaryError, match="objects.ctb: must be a mapping"):
        build_world(objects_yaml=bad)
    bad.write_text((OPS_DIR / "objects.yaml").read_text().replace("DICT_4X4_50", "DICT_6X6_250"))
    with pytest.raises(ValueError, match="DICT_4X4_50"):
        build_world(objects_yaml=bad)


def test_egl_is_set() -> None:
    assert os.environ.get("MUJOCO_GL") == "egl"
