"""The flight world: the robot, the rack (from ops/map.yaml), the CTB, its restraint and markers.

The rack is built from the same boxes the planner reads (``ops/map.yaml``); the printed ArUco
markers are placed from the object dictionary (``ops/objects.yaml``) so that a fault can move a
marker away from where the dictionary says it is. The bag is a free body: only contact moves it.

The restraint (:mod:`flight.robot.sim.restraint`) is fitted to the bag's pose in its bay.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import cv2
import mujoco
import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from flight.robot.sim import model as robot_model
from flight.robot.sim.restraint import Bay, RestraintSpec, build_restraint

__all__ = [
    "BAG_HALF",
    "BAG_POSE",
    "BAY",
    "MarkerSpec",
    "OPS_DIR",
    "World",
    "build_world",
    "load_markers",
]

OPS_DIR = Path(__file__).resolve().parents[3] / "ops"

# The bag (single CTB): 0.25 deep (x), 0.50 wide (y), 0.42 high (z) in its own frame; it sits on
# the shelf (top at z = 1.0) with its front face 0.2 m inside the rack, facing the robot (-x odom).
BAG_HALF = (0.125, 0.25, 0.21)
BAG_MASS = 1.8
BAG_FRICTION = 0.2  # Nomex on the shelf; the contact uses the larger of the two geoms
BAG_POSE = (np.array([2.175, 0.0, 1.0 + BAG_HALF[2]]), np.array([0.0, 0.0, 0.0, 1.0]))  # yaw pi
HANDLE_R = 0.012
# The front handle sits on the face's top edge: a bar along y, 0.045 m in front of the face and
# 0.02 m above the top, so a palm-down hand wraps it with the fingers curling down behind it.
FRONT_HANDLE = (BAG_HALF[0] + 0.045, BAG_HALF[2] + 0.02)  # (x, z) of the bar's axis, bag frame
HANDLE_Z = 0.12  # side handles

# The bag's bay: front centre on the shelf top, yaw, inner width between the walls
BAY = Bay(front_centre=(1.85, 0.0, 1.0), yaw=0.0, inner_width=0.99)

_WORLD_CONTACT = {"contype": "1", "conaffinity": "3"}
_RACK_RGBA = "0.72 0.74 0.78 1"


@dataclass(frozen=True)
class MarkerSpec:
    """One printed marker, as the object dictionary describes it."""

    object: str
    id: int
    size: float
    quiet_zone: float
    marker_in_object: tuple[np.ndarray, np.ndarray]  # position, quaternion (w, x, y, z)


@dataclass
class World:
    """A compiled world and the indices the simulation, renderer and oracle need."""

    model: mujoco.MjModel
    xml: str
    markers: dict[int, MarkerSpec]
    marker_geom: dict[int, int]  # marker id -> geom id
    hooks: list[Any] = field(default_factory=list)  # faults (flight/robot/sim/faults.py), called by physics

    def body(self, name: str) -> int:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)

    def joint(self, name: str) -> int:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def geom(self, name: str) -> int:
        return mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)


def _f(*vals: float) -> str:
    return " ".join(f"{v:.6g}" for v in vals)


def _quat_wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    return np.array([w, x, y, z])


def load_markers(objects_yaml: Path) -> dict[int, MarkerSpec]:
    """Parse the object dictionary's markers; a malformed entry raises ValueError naming it."""
    doc = yaml.safe_load(Path(objects_yaml).read_text())
    if not isinstance(doc, dict) or doc.get("aruco_dictionary") != "DICT_4X4_50":
        raise ValueError(f"{objects_yaml}: expected aruco_dictionary: DICT_4X4_50")
    out: dict[int, MarkerSpec] = {}
    for obj, entry in (doc.get("objects") or {}).items():
        for m in entry.get("markers") or []:
            try:
                oim = m["object_in_marker"]
                rot = Rotation.from_euler("xyz", oim["rpy_deg"], degrees=True)
                pos = np.asarray(oim["position"], float)
                inv = rot.inv()
                spec = MarkerSpec(obj, int(m["id"]), float(m["size"]), float(m.get("quiet_zone", 0.2 * m["size"])),
                                  (-inv.apply(pos), _quat_wxyz(inv)))
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"{objects_yaml}: bad marker entry under {obj!r}: {m!r} ({exc})") from exc
            if spec.id in out:
                raise ValueError(f"{objects_yaml}: marker id {spec.id} used twice")
            out[spec.id] = spec
    return out


def marker_png(marker_id: int, size: float, quiet_zone: float) -> bytes:
    """The printed marker with its white quiet zone, as PNG bytes (20 px per module)."""
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    px = 6 * 20
    img = cv2.aruco.generateImageMarker(dictionary, marker_id, px, borderBits=1)
    pad = int(round(px * quiet_zone / size))
    img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_GRAY2RGB))
    if not ok:
        raise RuntimeError("PNG encoding of a marker failed")
    return buf.tobytes()


def _rack(world: ET.Element, map_yaml: Path) -> None:
    doc = yaml.safe_load(Path(map_yaml).read_text())
    if not isinstance(doc, dict) or doc.get("frame") != "odom" or not doc.get("boxes"):
        raise ValueError(f"{map_yaml}: expected frame: odom and a list of boxes")
    for box in doc["boxes"]:
        try:
            size = np.asarray(box["size"], float) / 2
            pos = np.asarray(box["pose"]["position"], float)
            quat = _quat_wxyz(Rotation.from_euler("xyz", box["pose"]["rpy_deg"], degrees=True))
            name = str(box["name"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{map_yaml}: bad box {box!r} ({exc})") from exc
        ET.SubElement(world, "geom", name=name, type="box", size=_f(*size), pos=_f(*pos), quat=_f(*quat),
                      rgba=_RACK_RGBA, friction="0.15 0.01 0.001", **_WORLD_CONTACT)


def _marker_geom(body: ET.Element, spec: MarkerSpec) -> None:
    pos, quat = spec.marker_in_object
    half = spec.size / 2 + spec.quiet_zone
    # a thin plate whose +z face carries the texture: image right = geom +x, image up = geom +y;
    # shifted by half its thickness so its printed face lies at the marker frame's origin
    plate_pos = pos - Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]]).apply([0, 0, 0.0004])
    ET.SubElement(body, "geom", name=f"marker_{spec.id}", type="box", size=_f(half, half, 0.0004),
                  pos=_f(*plate_pos), quat=_f(*quat), material=f"mat_marker_{spec.id}", contype="0",
                  conaffinity="0", mass="0")


def _bag(world: ET.Element, markers: Sequence[MarkerSpec]) -> None:
    pos, quat = BAG_POSE
    bag = ET.SubElement(world, "body", name="ctb", pos=_f(*pos), quat=_f(*quat))
    ET.SubElement(bag, "freejoint", name="ctb_free")
    hx, hy, hz = BAG_HALF
    fr = _f(BAG_FRICTION, 0.01, 0.001)
    ET.SubElement(bag, "geom", name="ctb_box", type="box", size=_f(*BAG_HALF), mass=_f(BAG_MASS - 0.1),
                  rgba="0.86 0.84 0.76 1", friction=fr, **_WORLD_CONTACT)
    hcol = "0.25 0.3 0.45 1"
    fx, fz = FRONT_HANDLE
    ET.SubElement(bag, "geom", name="ctb_front_handle", type="capsule", size=_f(HANDLE_R),
                  fromto=_f(fx, -0.07, fz, fx, 0.07, fz), mass="0.03", rgba=hcol, friction="1 0.01 0.001",
                  **_WORLD_CONTACT)
    for y in (-0.077, 0.077):
        # brackets from the face's top edge out to the bar
        ET.SubElement(bag, "geom", name=f"ctb_front_post_{'r' if y > 0 else 'l'}", type="box",
                      size=_f((fx - hx) / 2 + 0.006, 0.006, 0.02), pos=_f((fx + hx) / 2 + 0.003, y, fz - 0.008),
                      mass="0.005", rgba=hcol, **_WORLD_CONTACT)
    for side, y in (("r", hy + 0.04), ("l", -hy - 0.04)):
        ET.SubElement(bag, "geom", name=f"ctb_side_handle_{side}", type="capsule", size=_f(HANDLE_R),
                      fromto=_f(-0.07, y, HANDLE_Z, 0.07, y, HANDLE_Z), mass="0.03", rgba=hcol,
                      friction="1 0.01 0.001", **_WORLD_CONTACT)
        for x in (-0.075, 0.075):
            ET.SubElement(bag, "geom", type="box", size=_f(0.006, 0.02, 0.011),
                          pos=_f(x, math.copysign(hy + 0.02, y), HANDLE_Z), mass="0.005", rgba=hcol,
                          **_WORLD_CONTACT)
    for spec in markers:
        _marker_geom(bag, spec)


def build_world(objects_yaml: Path | str = OPS_DIR / "objects.yaml", map_yaml: Path | str = OPS_DIR / "map.yaml",
                faults: Sequence[Any] = ()) -> World:
    """Compile robot + rack + bag + restraint; faults with ``on_build(world)`` edit the model."""
    markers = load_markers(Path(objects_yaml))
    by_object: dict[str, list[MarkerSpec]] = {}
    for spec in markers.values():
        by_object.setdefault(spec.object, []).append(spec)
    unknown = set(by_object) - {"ctb", "restraint"}
    if unknown:
        raise ValueError(f"{objects_yaml}: the world has no object(s) {sorted(unknown)}")

    root = ET.Element("mujoco", model="r2_rack_ctb")
    root.extend(robot_model.compiler_and_options())
    visual = root.find("visual")
    assert visual is not None
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.45 0.45 0.45", specular="0 0 0")
    asset = ET.SubElement(root, "asset")
    assets: dict[str, bytes] = {}
    for spec in markers.values():
        fname = f"marker_{spec.id}.png"
        assets[fname] = marker_png(spec.id, spec.size, spec.quiet_zone)
        ET.SubElement(asset, "texture", name=f"tex_marker_{spec.id}", type="2d", file=fname)
        ET.SubElement(asset, "material", name=f"mat_marker_{spec.id}", texture=f"tex_marker_{spec.id}",
                      specular="0", shininess="0", reflectance="0", rgba="1 1 1 1")
    ET.SubElement(asset, "texture", name="tex_floor", type="2d", builtin="checker", width="256", height="256",
                  rgb1="0.35 0.37 0.4", rgb2="0.3 0.32 0.35")
    ET.SubElement(asset, "material", name="mat_floor", texture="tex_floor", texrepeat="8 8")

    world = ET.SubElement(root, "worldbody")
    body, sections = robot_model.robot_parts()
    world.append(body)
    ET.SubElement(world, "light", name="ceiling", pos="1.5 0 3.2", dir="0.3 0 -1", diffuse="0.6 0.6 0.6",
                  castshadow="false")
    ET.SubElement(world, "geom", name="floor", type="plane", size="6 6 0.1", material="mat_floor",
                  contype="1", conaffinity="1")
    _rack(world, Path(map_yaml))
    _bag(world, by_object.get("ctb", []))
    root.extend(sections)
    build_restraint(world, ET.SubElement(root, "equality"), ET.SubElement(root, "contact"),
                    ET.SubElement(root, "tendon"), bag_pose=BAG_POSE, bag_half=BAG_HALF, bay=BAY,
                    spec=RestraintSpec(), markers=by_object.get("restraint", []), marker_geom=_marker_geom)
    keyframe = ET.SubElement(root, "keyframe")
    home = [robot_model.HOME_POSTURE[name] for name in _tree_joint_order()]
    pos, quat = BAG_POSE
    ET.SubElement(keyframe, "key", name="home", qpos=_f(*home, *pos, *quat, 0.0, 0.0),
                  ctrl=_f(*[robot_model.HOME_POSTURE[n] for n in robot_model.joint_specs()]))
    ET.indent(root)
    xml = ET.tostring(root, encoding="unicode")
    compiled = mujoco.MjModel.from_xml_string(xml, assets)
    out = World(compiled, xml, markers, {}, list(faults))
    out.marker_geom = {mid: out.geom(f"marker_{mid}") for mid in markers}
    for hook in out.hooks:
        if hasattr(hook, "on_build"):
            hook.on_build(out)
    return out


def _tree_joint_order() -> list[str]:
    m = mujoco.MjModel.from_xml_string(robot_model.robot_mjcf())
    return [m.joint(i).name for i in range(m.njnt)]
