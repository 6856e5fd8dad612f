"""The flight world: the robot, the rack (from ops/map.yaml), the CTB, its restraint and markers.

The rack is built from the same boxes the planner reads (``ops/map.yaml``); the printed ArUco
markers are placed from the object dictionary (``ops/objects.yaml``) so that a fault can move a
marker away from where the dictionary says it is. The bag is a free body: only contact moves it.

What varies from trial to trial (the rack against the map, the bag's slot, pose, size, mass and
friction, the other slots' contents (bags with their slot's markers, or unmarked boxes), the restraint's forces and crossing, the markers' print
errors, light and sensor noise) comes from a :class:`~flight.robot.sim.world_spec.WorldSpec`;
the default spec is the nominal world. A half CTB carries the dictionary's markers at the same
place relative to its front handle as a single one does, so one template fits both. The
restraint (:mod:`flight.robot.sim.restraint`) is fitted to the bag's pose in its bay.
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
from scipy.spatial.transform import Rotation

from flight.geometry import rotation_of
from flight.perception.dictionary import DictionaryError, load_dictionary
from flight.robot.sim import model as robot_model
from flight.robot.sim.restraint import Bay, build_restraint
from flight.robot.sim.sensing import CameraEffects
from shared.rack_map import LABEL_SLOT, RACK_ONE, load_rack_map, slot_name
from flight.robot.sim.world_spec import (
    BAG_SIZES, BAY_HALF_WIDTH, RACK_FRONT_X, RACKS, SLOT_X, SLOTS, WorldSpec, layout_transform, rack_transform,
)

__all__ = [
    "BAG_HALF",
    "BAG_POSE",
    "BAY",
    "PrintedMarker",
    "OPS_DIR",
    "World",
    "build_world",
    "load_markers",
    "other_bag_object",
    "rack_label_object",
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

# The nominal bag's bay: front centre on the shelf top, yaw, inner width between the walls
BAY = Bay(front_centre=(RACK_FRONT_X, 0.0, 1.0), yaw=0.0, inner_width=2 * BAY_HALF_WIDTH)

_WORLD_CONTACT = {"contype": "1", "conaffinity": "3"}
_RACK_RGBA = "0.72 0.74 0.78 1"


@dataclass(frozen=True)
class PrintedMarker:
    """One marker as the world prints it: its object, and its pose on that object (the inverse of
    the dictionary's object-in-marker pose)."""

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
    markers: dict[int, PrintedMarker]
    marker_geom: dict[int, int]  # marker id -> geom id
    hooks: list[Any] = field(default_factory=list)  # faults (flight/robot/sim/faults.py), called by physics
    spec: WorldSpec = field(default_factory=WorldSpec)
    bag_start: tuple[np.ndarray, np.ndarray] = BAG_POSE  # the bag's pose as built (position, quaternion)
    # the bag's rack as built: (R, t) with p_true = R @ p_layout + t (rack one: p_layout = p_map)
    rack: tuple[np.ndarray, np.ndarray] = (np.eye(3), np.zeros(3))
    rack_front_x: float = 0.0  # a rack's front (its ledge), layout frame
    racks: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # every rack as ``rack``
    # slot -> (body, the bag template's frame in that body): every bag the rack holds, the frame
    # its markers place (a half bag's sits lower than its centre, as its handle does)
    slot_bags: dict[str, tuple[str, np.ndarray]] = field(default_factory=dict)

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


def load_markers(objects_yaml: Path) -> dict[int, PrintedMarker]:
    """The dictionary's markers as the world prints them (read by the one dictionary parser, so
    a malformed file is refused naming its file and field: :class:`DictionaryError`)."""
    dictionary = load_dictionary(objects_yaml)
    if dictionary.aruco_dictionary != "DICT_4X4_50":
        raise DictionaryError(str(objects_yaml), "aruco_dictionary", "the simulated world prints DICT_4X4_50 markers only")
    out: dict[int, PrintedMarker] = {}
    for obj in dictionary.objects.values():
        for m in obj.markers:
            inv = rotation_of(m.object_in_marker).inv()
            quiet = m.quiet_zone if m.quiet_zone is not None else 0.2 * m.size
            out[m.id] = PrintedMarker(obj.name, m.id, m.size, quiet, (-inv.apply(m.object_in_marker.position), _quat_wxyz(inv)))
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




def _rack(world: ET.Element, map_yaml: Path, spec: WorldSpec) -> float:
    """The map's boxes, each at its true rack's pose; returns a rack's front x in the layout."""
    front = math.inf
    for box in load_rack_map(map_yaml).boxes:
        rot, shift = rack_transform(spec.rack_of(box.rack), RACKS[box.rack])
        size, pos, name = np.asarray(box.size) / 2, np.asarray(box.position), box.name
        r_box = Rotation.from_euler("xyz", box.rpy_deg, degrees=True)
        if box.rack == RACK_ONE:
            front = min(front, float(pos[0] - size[0]))
        quat = _quat_wxyz(Rotation.from_matrix(rot) * r_box)
        ET.SubElement(world, "geom", name=name, type="box", size=_f(*size), pos=_f(*(rot @ pos + shift)),
                      quat=_f(*quat), rgba=_RACK_RGBA, friction="0.15 0.01 0.001", **_WORLD_CONTACT)
    return front


def _printed(marker: PrintedMarker, spec: WorldSpec, lift: np.ndarray) -> PrintedMarker:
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
    return PrintedMarker(marker.object, marker.id, marker.size, marker.quiet_zone, (pos + lift, _quat_wxyz(r_m)))


def _marker_geom(body: ET.Element, spec: PrintedMarker) -> None:
    pos, quat = spec.marker_in_object
    half = spec.size / 2 + spec.quiet_zone
    # a thin plate whose +z face carries the texture: image right = geom +x, image up = geom +y;
    # shifted by half its thickness so its printed face lies at the marker frame's origin
    plate_pos = pos - Rotation.from_quat([quat[1], quat[2], quat[3], quat[0]]).apply([0, 0, 0.0004])
    ET.SubElement(body, "geom", name=f"marker_{spec.id}", type="box", size=_f(half, half, 0.0004),
                  pos=_f(*plate_pos), quat=_f(*quat), material=f"mat_marker_{spec.id}", contype="0",
                  conaffinity="0", mass="0")


def _heading(rot: np.ndarray) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


def _bag_pose(spec: WorldSpec, rack: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The bag's start pose in odom: its slot's place, shifted and turned in the bay, on its true rack."""
    bag, slot = spec.bag, SLOTS[spec.bag.slot]
    rot, shift = rack
    p_layout = np.array([SLOT_X + bag.depth_m, slot.y + bag.sideways_m, slot.shelf_top + BAG_SIZES[bag.size][2]])
    yaw = math.pi + math.radians(bag.yaw_deg) + _heading(rot)
    return rot @ p_layout + shift, np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _bag(world: ET.Element, markers: Sequence[PrintedMarker], spec: WorldSpec,
         pose: tuple[np.ndarray, np.ndarray]) -> None:
    pos, quat = pose
    bag = ET.SubElement(world, "body", name="ctb", pos=_f(*pos), quat=_f(*quat))
    ET.SubElement(bag, "freejoint", name="ctb_free")
    half = BAG_SIZES[spec.bag.size]
    fr = _f(spec.bag.friction, 0.01, 0.001)
    ET.SubElement(bag, "geom", name="ctb_box", type="box", size=_f(*half), mass=_f(spec.bag.mass_kg - 0.1),
                  rgba="0.86 0.84 0.76 1", friction=fr, **_WORLD_CONTACT)
    _handles(bag, half, "ctb_")
    lift = _template_lift(spec.bag.size)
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


def other_bag_object(slot: str) -> str:
    """The object dictionary's name of the bag another slot holds (its markers' object)."""
    return f"bag_{slot.replace('-', '_')}"


def rack_label_object(rack: str) -> str:
    """The object dictionary's name of a rack's labels (markers fixed to its front, if it has
    any): the rack's name. Its frame is the rack's :data:`LABEL_SLOT` frame (ops/objects.yaml)."""
    return rack


def _labels(world: ET.Element, spec: WorldSpec, markers: dict[str, list[PrintedMarker]]) -> None:
    """Each rack's front labels, fixed to the true rack: their object frame at the front of the
    layout's :data:`LABEL_SLOT` bay, on its shelf, +x out of the rack."""
    for rack in RACKS:
        printed = markers.get(rack_label_object(rack), [])
        if not printed:
            continue
        rot, shift = layout_transform(spec, rack)
        pos = rot @ np.array([RACK_FRONT_X, 0.0, SLOTS[slot_name(rack, LABEL_SLOT)].shelf_top]) + shift
        quat = _quat_wxyz(Rotation.from_matrix(rot) * Rotation.from_euler("z", 180, degrees=True))
        body = ET.SubElement(world, "body", name=f"{rack}_labels", pos=_f(*pos), quat=_f(*quat))
        for marker in printed:
            _marker_geom(body, _printed(marker, spec, np.zeros(3)))


def _template_lift(size: str) -> np.ndarray:
    """Where a bag's template frame sits in its body (its markers keep their place by the handle)."""
    return np.array([0.0, 0.0, BAG_SIZES[size][2] - BAG_HALF[2]])


def _others(world: ET.Element, spec: WorldSpec, markers: dict[str, list[PrintedMarker]]) -> dict[str, tuple[str, np.ndarray]]:
    """What stands in the other slots, fixed to their racks (the robot does not handle them): bags
    carrying their slot's bag object's markers (placed as the ctb's, a half bag's as a half
    CTB's), or boxes without markers; returns the bags' slots, bodies and template frames."""
    bags: dict[str, tuple[str, np.ndarray]] = {}
    for filled, kind in sorted(spec.others.items()):
        if kind == "empty":
            continue
        slot = SLOTS[filled]
        rot, shift = layout_transform(spec, slot.rack)
        r_quat = _f(*_quat_wxyz(Rotation.from_matrix(rot) * Rotation.from_euler("z", 180, degrees=True)))
        half = _CLUTTER_BOX if kind == "box" else BAG_SIZES[kind]
        # set back so the front stands where a nominal bag's does, a little deeper for a box
        x = SLOT_X + (0.06 if kind == "box" else 0.0) + half[0] - BAG_HALF[0]
        pos = rot @ np.array([x, slot.y, slot.shelf_top + half[2]]) + shift
        name = f"slot_{filled.replace('-', '_')}"
        body = ET.SubElement(world, "body", name=name, pos=_f(*pos), quat=r_quat)
        rgba = "0.55 0.45 0.35 1" if kind == "box" else "0.82 0.80 0.72 1"
        ET.SubElement(body, "geom", name=f"{name}_{kind}", type="box", size=_f(*half), rgba=rgba,
                      friction="0.3 0.01 0.001", **_WORLD_CONTACT)
        if kind != "box":
            _handles(body, half, f"{name}_")
            lift = _template_lift(kind)
            for marker in markers.get(other_bag_object(filled), []):
                _marker_geom(body, _printed(marker, spec, lift))
            bags[filled] = (name, lift)
    return bags


def _bay(spec: WorldSpec, rack: tuple[np.ndarray, np.ndarray]) -> Bay:
    """The bag's bay as built: its slot's open front at its true rack's pose."""
    rot, shift = rack
    slot = SLOTS[spec.bag.slot]
    front = rot @ np.array([RACK_FRONT_X, slot.y, slot.shelf_top]) + shift
    return Bay(front_centre=tuple(float(v) for v in front), yaw=_heading(rot), inner_width=2 * BAY_HALF_WIDTH)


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
    by_object: dict[str, list[PrintedMarker]] = {}
    for marker in markers.values():
        by_object.setdefault(marker.object, []).append(marker)
    unknown = set(by_object) - {"ctb", "restraint", *(other_bag_object(s) for s in SLOTS),
                                *(rack_label_object(r) for r in RACKS)}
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
    racks = {name: layout_transform(spec, name) for name in RACKS}
    rack = racks[SLOTS[spec.bag.slot].rack]
    rack_front = _rack(world, Path(map_yaml), spec)
    bag_pose = _bag_pose(spec, rack)
    _bag(world, by_object.get("ctb", []), spec, bag_pose)
    slot_bags = {spec.bag.slot: ("ctb", _template_lift(spec.bag.size)), **_others(world, spec, by_object)}
    _labels(world, spec, by_object)
    root.extend(sections)
    bag_half = BAG_SIZES[spec.bag.size]
    try:
        build_restraint(world, ET.SubElement(root, "equality"), ET.SubElement(root, "contact"),
                        ET.SubElement(root, "tendon"), bag_pose=bag_pose, bag_half=bag_half, bay=_bay(spec, rack),
                        spec=spec.restraint.builder_spec(bag_half),
                        markers=[_printed(m, spec, np.zeros(3)) for m in by_object.get("restraint", [])],
                        marker_geom=_marker_geom)
    except ValueError as exc:
        raise ValueError(f"world: the restraint cannot be built for this bag: {exc}") from None
    keyframe = ET.SubElement(root, "keyframe")
    home = [robot_model.HOME_POSTURE[name] for name in _tree_joint_order()]
    pos, quat = bag_pose
    ET.SubElement(keyframe, "key", name="home", qpos=_f(*home, *pos, *quat, 0.0, 0.0),
                  ctrl=_f(*[robot_model.HOME_POSTURE[n] for n in robot_model.joint_specs()]))
    ET.indent(root)
    xml = ET.tostring(root, encoding="unicode")
    compiled = mujoco.MjModel.from_xml_string(xml, assets)
    out = World(compiled, xml, markers, {}, [], spec, bag_pose, rack, rack_front, racks, slot_bags)
    # the markers printed on something in this world (a slot's bag object only where it stands)
    out.marker_geom = {mid: g for mid in markers if (g := out.geom(f"marker_{mid}")) >= 0}
    if CameraEffects.needed(spec.sensing):
        out.hooks.append(CameraEffects.of(spec.sensing))
    out.hooks.extend(faults)
    for hook in out.hooks:
        if hasattr(hook, "on_build"):
            hook.on_build(out)
    return out


def _tree_joint_order() -> list[str]:
    m = mujoco.MjModel.from_xml_string(robot_model.robot_mjcf())
    return [m.joint(i).name for i in range(m.njnt)]
