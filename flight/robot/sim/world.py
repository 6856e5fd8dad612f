"""The flight world: the robot, the rack (from ops/map.yaml), the CTB, its restraint and markers.

The rack is built from the same boxes the planner reads (``ops/map.yaml``); the printed ArUco
markers are placed from the object dictionary (``ops/objects.yaml``) so that a fault can move a
marker away from where the dictionary says it is. The bag is a free body: only contact moves it.

What varies from trial to trial (the rack against the map, the bag's slot, pose, size, mass and
friction, the other slots' contents, the restraint's forces, the markers' print errors, light
and sensor noise) comes from a :class:`~flight.robot.sim.world_spec.WorldSpec`; the default
spec is the nominal world. A half CTB carries the dictionary's markers at the same place
relative to its front handle as a single one does, so one template fits both.

The restraint is a strap across the bag's front, 4 mm off its face, with a buckle housing at
its free end (the robot's right) and a spring retractor in the rack's left wall (the band runs
through a slot in the wall). A latch (an equality constraint on the strap's slide) holds it
shut; a spring-loaded push button in the housing unlatches it when pushed in by
``RELEASE_TRAVEL`` (which takes ``RELEASE_FORCE`` newtons), and the retractor pulls the strap
sideways until the housing is clear of the bag. The latch logic runs in
:mod:`flight.robot.sim.physics`.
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
from flight.robot.sim.sensing import CameraEffects
from flight.robot.sim.world_spec import (
    BAG_SIZES, SLOT_X, SLOTS, WorldSpec, bag_front_x, rack_transform,
)

__all__ = [
    "BAG_POSE",
    "BUTTON_STIFFNESS",
    "MarkerSpec",
    "OPS_DIR",
    "RELEASE_FORCE",
    "RELEASE_TRAVEL",
    "World",
    "build_world",
    "load_markers",
]

OPS_DIR = Path(__file__).resolve().parents[3] / "ops"

# The nominal bag (single CTB): 0.25 deep (x), 0.50 wide (y), 0.42 high (z) in its own frame; it
# sits on the lower shelf (top at z = 1.0) with its front face 0.2 m inside the rack, facing the
# robot (-x odom). The friction (Nomex on the shelf) wins: a contact uses the larger of two geoms.
BAG_HALF = BAG_SIZES["single"]
BAG_POSE = (np.array([SLOT_X, 0.0, 1.0 + BAG_HALF[2]]), np.array([0.0, 0.0, 0.0, 1.0]))  # yaw pi
HANDLE_R = 0.012
# The front handle sits on the face's top edge: a bar along y, 0.045 m in front of the face and
# 0.02 m above the top, so a palm-down hand wraps it with the fingers curling down behind it.
FRONT_HANDLE = (BAG_HALF[0] + 0.045, BAG_HALF[2] + 0.02)  # (x, z) of the bar's axis, bag frame
HANDLE_Z_SHARE = 0.12 / 0.21  # side handles, as a share of the half height
_STRAP_OFF_FACE = 0.004 + 0.015  # housing centre in front of the bag's face (band gap + half depth)

# Restraint of the nominal world, in odom: the buckle housing's centre (the "restraint" object's
# origin); the band runs from it to the retractor at the bay's left divider (inner face y = 0.42).
# In a drawn world it goes with the bag's bay and stands in front of the bag's most forward point.
HOUSING_CENTRE = np.array([2.031, -0.20, 1.155])
HOUSING_HALF = (0.015, 0.045, 0.075)
STRAP_BAND_END_Y = 0.51  # inside the wall's slot
STRAP_TRAVEL = 0.52  # the retractor pulls the housing this far (+y): clear of the bag (y <= 0.25)
BUTTON_R = 0.009
BUTTON_PROUD = 0.006  # the button stands this far out of the housing face
BUTTON_Z = -0.03  # in the housing frame
BUTTON_STIFFNESS = 2500.0  # N/m
BUTTON_PRELOAD = 0.003  # m of spring compression at rest
RELEASE_TRAVEL = 0.003  # m of button travel that unlatches the strap
RELEASE_FORCE = BUTTON_STIFFNESS * (RELEASE_TRAVEL + BUTTON_PRELOAD)  # 15 N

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
    spec: WorldSpec = field(default_factory=WorldSpec)
    bag_start: tuple[np.ndarray, np.ndarray] = BAG_POSE  # the bag's pose as built (position, quaternion)
    rack: tuple[np.ndarray, np.ndarray] = (np.eye(3), np.zeros(3))  # (R, t): p_true = R @ p_map + t
    rack_front_x: float = 0.0  # the rack's front (its ledge), map frame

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


_RESTRAINT_HARDWARE = ("strap_retractor", "buckle_catch")  # map boxes that go with the bag's restraint


def _rack(world: ET.Element, map_yaml: Path, rack: tuple[np.ndarray, np.ndarray], restraint_shift: np.ndarray) -> float:
    """The map's boxes at the true rack's pose (the restraint's hardware shifted to the bag's
    bay); returns the rack's front x in the map frame."""
    doc = yaml.safe_load(Path(map_yaml).read_text())
    if not isinstance(doc, dict) or doc.get("frame") != "odom" or not doc.get("boxes"):
        raise ValueError(f"{map_yaml}: expected frame: odom and a list of boxes")
    rot, shift = rack
    front = math.inf
    for box in doc["boxes"]:
        try:
            size = np.asarray(box["size"], float) / 2
            pos = np.asarray(box["pose"]["position"], float)
            r_box = Rotation.from_euler("xyz", box["pose"]["rpy_deg"], degrees=True)
            name = str(box["name"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{map_yaml}: bad box {box!r} ({exc})") from exc
        if name.startswith("rack_"):
            front = min(front, float(pos[0] - size[0]))
        if name in _RESTRAINT_HARDWARE:
            pos = pos + restraint_shift
        quat = _quat_wxyz(Rotation.from_matrix(rot) * r_box)
        ET.SubElement(world, "geom", name=name, type="box", size=_f(*size), pos=_f(*(rot @ pos + shift)),
                      quat=_f(*quat), rgba=_RACK_RGBA, friction="0.15 0.01 0.001", **_WORLD_CONTACT)
    return front


def _printed(marker: MarkerSpec, spec: WorldSpec, lift: np.ndarray) -> MarkerSpec:
    """The marker as printed and stuck on: its error in its own face's plane, plus ``lift``
    (object frame) for a half CTB, whose markers keep their place relative to the front handle."""
    err = spec.markers.get(marker.id)
    pos, quat = marker.marker_in_object
    if err is None and not lift.any():
        return marker
    r_m = Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]])
    if err is not None:
        pos = pos + r_m.apply([err.dx_m, err.dy_m, 0.0])
        r_m = r_m * Rotation.from_euler("z", err.rot_deg, degrees=True)
    return MarkerSpec(marker.object, marker.id, marker.size, marker.quiet_zone, (pos + lift, _quat_wxyz(r_m)))


def _marker_geom(body: ET.Element, spec: MarkerSpec) -> None:
    pos, quat = spec.marker_in_object
    half = spec.size / 2 + spec.quiet_zone
    # a thin plate whose +z face carries the texture: image right = geom +x, image up = geom +y;
    # shifted by half its thickness so its printed face lies at the marker frame's origin
    plate_pos = pos - Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]]).apply([0, 0, 0.0004])
    ET.SubElement(body, "geom", name=f"marker_{spec.id}", type="box", size=_f(half, half, 0.0004),
                  pos=_f(*plate_pos), quat=_f(*quat), material=f"mat_marker_{spec.id}", contype="0",
                  conaffinity="0", mass="0")


def _bag_pose(spec: WorldSpec, rack: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The bag's start pose in odom: its slot's place, shifted and turned in the bay, on the true rack."""
    bag, slot = spec.bag, SLOTS[spec.bag.slot]
    rot, shift = rack
    p_map = np.array([SLOT_X + bag.depth_m, slot.y + bag.sideways_m, slot.shelf_top + BAG_SIZES[bag.size][2]])
    yaw = math.pi + math.radians(bag.yaw_deg + spec.rack.yaw_deg)
    return rot @ p_map + shift, np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _bag(world: ET.Element, markers: Sequence[MarkerSpec], spec: WorldSpec,
         pose: tuple[np.ndarray, np.ndarray]) -> None:
    pos, quat = pose
    bag = ET.SubElement(world, "body", name="ctb", pos=_f(*pos), quat=_f(*quat))
    ET.SubElement(bag, "freejoint", name="ctb_free")
    half = BAG_SIZES[spec.bag.size]
    fr = _f(spec.bag.friction, 0.01, 0.001)
    ET.SubElement(bag, "geom", name="ctb_box", type="box", size=_f(*half), mass=_f(spec.bag.mass_kg - 0.1),
                  rgba="0.86 0.84 0.76 1", friction=fr, **_WORLD_CONTACT)
    _handles(bag, half, "ctb_")
    lift = np.array([0.0, 0.0, half[2] - BAG_HALF[2]])
    for marker in markers:
        _marker_geom(bag, _printed(marker, spec, lift))


def _handles(bag: ET.Element, half: tuple[float, float, float], prefix: str) -> None:
    """The front handle on the top edge of the front face and a handle on each side."""
    hx, hy, hz = half
    hcol = "0.25 0.3 0.45 1"
    fx, fz = hx + FRONT_HANDLE[0] - BAG_HALF[0], hz + FRONT_HANDLE[1] - BAG_HALF[2]
    ET.SubElement(bag, "geom", name=f"{prefix}front_handle", type="capsule", size=_f(HANDLE_R),
                  fromto=_f(fx, -0.07, fz, fx, 0.07, fz), mass="0.03", rgba=hcol, friction="1 0.01 0.001",
                  **_WORLD_CONTACT)
    for y in (-0.077, 0.077):
        # brackets from the face's top edge out to the bar
        ET.SubElement(bag, "geom", name=f"{prefix}front_post_{'r' if y > 0 else 'l'}", type="box",
                      size=_f((fx - hx) / 2 + 0.006, 0.006, 0.02), pos=_f((fx + hx) / 2 + 0.003, y, fz - 0.008),
                      mass="0.005", rgba=hcol, **_WORLD_CONTACT)
    side_z = HANDLE_Z_SHARE * hz
    for side, y in (("r", hy + 0.04), ("l", -hy - 0.04)):
        ET.SubElement(bag, "geom", name=f"{prefix}side_handle_{side}", type="capsule", size=_f(HANDLE_R),
                      fromto=_f(-0.07, y, side_z, 0.07, y, side_z), mass="0.03", rgba=hcol,
                      friction="1 0.01 0.001", **_WORLD_CONTACT)
        for x in (-0.075, 0.075):
            ET.SubElement(bag, "geom", type="box", size=_f(0.006, 0.02, 0.011),
                          pos=_f(x, math.copysign(hy + 0.02, y), side_z), mass="0.005", rgba=hcol,
                          **_WORLD_CONTACT)


_CLUTTER_BOX = (0.14, 0.17, 0.14)  # half extents of a clutter box


def _others(world: ET.Element, spec: WorldSpec, rack: tuple[np.ndarray, np.ndarray]) -> list[str]:
    """What stands in the other slots: bags without markers, or boxes, fixed to the rack (the
    robot does not handle them); returns their bodies' names."""
    rot, shift = rack
    names = []
    r_quat = _f(*_quat_wxyz(Rotation.from_matrix(rot) * Rotation.from_euler("z", 180, degrees=True)))
    for slot_name, kind in sorted(spec.others.items()):
        if kind == "empty":
            continue
        slot = SLOTS[slot_name]
        half = _CLUTTER_BOX if kind == "box" else BAG_SIZES[kind]
        # set back so the front stands where a nominal bag's does, a little deeper for a box
        x = SLOT_X + (0.06 if kind == "box" else 0.0) + half[0] - BAG_HALF[0]
        pos = rot @ np.array([x, slot.y, slot.shelf_top + half[2]]) + shift
        name = f"slot_{slot_name.replace('-', '_')}"
        body = ET.SubElement(world, "body", name=name, pos=_f(*pos), quat=r_quat)
        names.append(name)
        rgba = "0.55 0.45 0.35 1" if kind == "box" else "0.82 0.80 0.72 1"
        ET.SubElement(body, "geom", name=f"{name}_{kind}", type="box", size=_f(*half), rgba=rgba,
                      friction="0.3 0.01 0.001", **_WORLD_CONTACT)
        if kind != "box":
            _handles(body, half, f"{name}_")
    return names


def _restraint(world: ET.Element, markers: Sequence[MarkerSpec]) -> None:
    """The strap (a slide along +y odom), its buckle housing and the push button."""
    strap = ET.SubElement(world, "body", name="restraint_strap", pos=_f(*HOUSING_CENTRE))
    ET.SubElement(strap, "joint", name="restraint_strap_slide", type="slide", axis="0 1 0",
                  range=_f(0.0, STRAP_TRAVEL), stiffness="15", springref="0.8", damping="25", armature="0.2")
    col = "0.2 0.45 0.25 1"
    y0 = HOUSING_HALF[1]
    length = STRAP_BAND_END_Y - HOUSING_CENTRE[1] - y0
    ET.SubElement(strap, "geom", name="strap_band", type="box", size=_f(0.004, length / 2, 0.02),
                  pos=_f(HOUSING_HALF[0] - 0.004, y0 + length / 2, -0.03), mass="0.15", rgba=col, **_WORLD_CONTACT)
    # the housing is the "restraint" object: its frame has +x towards the robot (yaw pi)
    housing = ET.SubElement(strap, "body", name="restraint", pos="0 0 0", quat="0 0 0 1")
    ET.SubElement(housing, "geom", name="buckle_housing", type="box", size=_f(*HOUSING_HALF), mass="0.25",
                  rgba="0.15 0.15 0.17 1", friction="0.8 0.01 0.001", **_WORLD_CONTACT)
    for spec in markers:
        _marker_geom(housing, spec)
    button = ET.SubElement(housing, "body", name="buckle_button", pos=_f(HOUSING_HALF[0] + BUTTON_PROUD, 0, BUTTON_Z))
    # +x of the housing points out of its face: pressing moves the button along -x
    ET.SubElement(button, "joint", name="buckle_button_slide", type="slide", axis="-1 0 0",
                  range=_f(0.0, BUTTON_PROUD + 0.002), stiffness=_f(BUTTON_STIFFNESS), springref=_f(-BUTTON_PRELOAD),
                  damping="25", armature="0.05", solreflimit="0.004 1")  # about critically damped
    # the body's origin is the button's front face; the cap reaches 8 mm into the housing
    ET.SubElement(button, "geom", name="buckle_button", type="cylinder", size=_f(BUTTON_R, 0.007),
                  pos="-0.007 0 0", quat=_f(*_quat_wxyz(Rotation.from_euler("y", 90, degrees=True))), mass="0.005",
                  rgba="0.85 0.1 0.1 1", friction="0.8 0.01 0.001", **_WORLD_CONTACT)


def _restraint_place(spec: WorldSpec) -> np.ndarray:
    """Where the restraint's housing goes in the map frame: the bag's bay, in front of the bag's
    most forward point, the band crossing ``cross_z`` above the shelf."""
    slot = SLOTS[spec.bag.slot]
    return np.array([bag_front_x(spec.bag) - _STRAP_OFF_FACE, HOUSING_CENTRE[1] + slot.y,
                     slot.shelf_top + spec.restraint.cross_z - _BAND_Z])


_BAND_Z = -0.03  # the band's centre below the housing's (see _restraint)


def _lights(root: ET.Element, world: ET.Element, spec: WorldSpec) -> None:
    s = spec.sensing
    visual = root.find("visual")
    assert visual is not None
    k = s.light_intensity
    ET.SubElement(visual, "headlight", ambient=_f(*[0.35 * k] * 3), diffuse=_f(*[0.45 * k] * 3), specular="0 0 0")
    tilt, az = math.radians(s.light_tilt_deg), math.radians(s.light_azimuth_deg)
    direction = (math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), -math.cos(tilt))
    ET.SubElement(world, "light", name="ceiling", pos="1.5 0 3.2", dir=_f(*direction), diffuse=_f(*[0.6 * k] * 3),
                  castshadow="false")


def build_world(objects_yaml: Path | str = OPS_DIR / "objects.yaml", map_yaml: Path | str = OPS_DIR / "map.yaml",
                faults: Sequence[Any] = (), spec: WorldSpec | None = None) -> World:
    """Compile robot + rack + bag + restraint as ``spec`` says (default: the nominal world);
    faults with ``on_build(world)`` edit the model."""
    spec = spec if spec is not None else WorldSpec()
    markers = load_markers(Path(objects_yaml))
    by_object: dict[str, list[MarkerSpec]] = {}
    for marker in markers.values():
        by_object.setdefault(marker.object, []).append(marker)
    unknown = set(by_object) - {"ctb", "restraint"}
    if unknown:
        raise ValueError(f"{objects_yaml}: the world has no object(s) {sorted(unknown)}")

    root = ET.Element("mujoco", model="r2_rack_ctb")
    root.extend(robot_model.compiler_and_options())
    asset = ET.SubElement(root, "asset")
    assets: dict[str, bytes] = {}
    for marker in markers.values():
        fname = f"marker_{marker.id}.png"
        assets[fname] = marker_png(marker.id, marker.size, marker.quiet_zone)
        ET.SubElement(asset, "texture", name=f"tex_marker_{marker.id}", type="2d", file=fname)
        ET.SubElement(asset, "material", name=f"mat_marker_{marker.id}", texture=f"tex_marker_{marker.id}",
                      specular="0", shininess="0", reflectance="0", rgba="1 1 1 1")
    ET.SubElement(asset, "texture", name="tex_floor", type="2d", builtin="checker", width="256", height="256",
                  rgb1="0.35 0.37 0.4", rgb2="0.3 0.32 0.35")
    ET.SubElement(asset, "material", name="mat_floor", texture="tex_floor", texrepeat="8 8")

    world = ET.SubElement(root, "worldbody")
    body, sections = robot_model.robot_parts()
    world.append(body)
    _lights(root, world, spec)
    ET.SubElement(world, "geom", name="floor", type="plane", size="6 6 0.1", material="mat_floor",
                  contype="1", conaffinity="1")
    rack = rack_transform(spec.rack)
    housing = _restraint_place(spec)
    rack_front = _rack(world, Path(map_yaml), rack, housing - HOUSING_CENTRE)
    bag_pose = _bag_pose(spec, rack)
    _bag(world, by_object.get("ctb", []), spec, bag_pose)
    _restraint(world, [_printed(m, spec, np.zeros(3)) for m in by_object.get("restraint", [])])
    strap = world.find("body[@name='restraint_strap']")
    assert strap is not None
    strap.set("pos", _f(*(rack[0] @ housing + rack[1])))
    strap.set("quat", _f(*_quat_wxyz(Rotation.from_matrix(rack[0]))))
    clutter = _others(world, spec, rack)
    root.extend(sections)
    equality = ET.SubElement(root, "equality")
    ET.SubElement(equality, "joint", name="restraint_latch", joint1="restraint_strap_slide", polycoef="0 0 0 0 0",
                  solref="0.005 1")
    # the band runs through the retractor and a slot in the rack's wall
    contact = ET.SubElement(root, "contact")
    ET.SubElement(contact, "exclude", body1="world", body2="restraint_strap")
    for name in clutter:  # its band runs on in front of a neighbour bay's contents, as through the wall
        ET.SubElement(contact, "exclude", body1=name, body2="restraint_strap")
    keyframe = ET.SubElement(root, "keyframe")
    home = [robot_model.HOME_POSTURE[name] for name in _tree_joint_order()]
    pos, quat = bag_pose
    ET.SubElement(keyframe, "key", name="home", qpos=_f(*home, *pos, *quat, 0.0, 0.0),
                  ctrl=_f(*[robot_model.HOME_POSTURE[n] for n in robot_model.joint_specs()]))
    ET.indent(root)
    xml = ET.tostring(root, encoding="unicode")
    compiled = mujoco.MjModel.from_xml_string(xml, assets)
    out = World(compiled, xml, markers, {}, [], spec, bag_pose, rack, rack_front)
    out.marker_geom = {mid: out.geom(f"marker_{mid}") for mid in markers}
    _restraint_forces(out)
    if CameraEffects.needed(spec.sensing):
        out.hooks.append(CameraEffects.of(spec.sensing))
    out.hooks.extend(faults)
    for hook in out.hooks:
        if hasattr(hook, "on_build"):
            hook.on_build(out)
    return out


def _restraint_forces(world: World) -> None:
    """The buckle's release force (the button's spring, as a stiff buckle's fault scales it) and
    the retractor's pull on the latched strap."""
    m, r = world.model, world.spec.restraint
    m.jnt_stiffness[world.joint("buckle_button_slide")] *= r.buckle_force_n / RELEASE_FORCE
    strap = world.joint("restraint_strap_slide")
    m.jnt_stiffness[strap] = r.strap_tension_n / float(m.qpos_spring[m.jnt_qposadr[strap]])


def _tree_joint_order() -> list[str]:
    m = mujoco.MjModel.from_xml_string(robot_model.robot_mjcf())
    return [m.joint(i).name for i in range(m.njnt)]
