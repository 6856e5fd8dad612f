"""What the simulated world is made of: one typed description, each field's physical range once.

The world builder (:mod:`flight.robot.sim.world`) takes a :class:`WorldSpec`; the scenario
file's ``world:`` section draws one per trial and is validated against :data:`FIELDS`. The
spec is the simulator's truth and the harness's: the autonomy believes ``ops/map.yaml`` and
its own sensors, never this.

Every rack (``ops/map.yaml``) has two shelves of three bays; a layout slot is ``<shelf>-<bay>``
with left/right as the robot facing the rack sees them (left = +y of the layout), and a slot's
name says its rack (:func:`shared.rack_map.slot_name`). The geometry here is the layout's (the
coordinates where rack one stands); each true rack stands at the map's pose plus its own drawn
offset (the rack as built against the rack as surveyed): ``rack`` for rack one, ``rack2`` for
rack two.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from flight.robot.sim.restraint import BUCKLE_FORCE_RANGE, STRAP_TENSION_RANGE, RestraintSpec, nominal_cross_z
from shared import values
from shared.errors import FileFieldError, in_file
from shared.rack_map import RACK_ONE, RackPose, load_rack_map, slot_name

__all__ = [
    "BAG_SIZES",
    "BAY_HALF_WIDTH",
    "FIELDS",
    "Field",
    "MARKER_FIELDS",
    "OTHER_KINDS",
    "RACKS",
    "RACK_BACK_X",
    "RACK_FRONT_X",
    "SLOTS",
    "SLOT_X",
    "BagSpec",
    "MarkerError",
    "RackSpec",
    "RestraintSection",
    "SensingSpec",
    "Slot",
    "WorldError",
    "WorldSpec",
    "bag_footprint_y",
    "bag_front_x",
    "layout_transform",
    "rack_transform",
    "world_from_dict",
]


@dataclass(frozen=True)
class Slot:
    """One bay of one shelf of one rack, in the layout's frame."""

    y: float  # bay centre
    shelf_top: float  # z of the shelf surface the contents stand on
    headroom: float  # clear height above the shelf
    rack: str = RACK_ONE
    shelf: str = "lower"


BAY_HALF_WIDTH = 0.42  # inner half width of every bay (0.84 m between dividers)
RACK_CENTRE = (2.28, 0.0)  # a rack's offset turns about this point (x, y of the layout)
RACK_FRONT_X = 1.85  # the bays' open front; the lower shelf's ledge runs 0.15 m further out
RACK_BACK_X = 2.69  # inner face of the back panel
SLOT_X = 2.175  # a bag's nominal centre, 0.2 m of bay in front of it
RACKS: dict[str, RackPose] = load_rack_map().racks
_RACK_SECTIONS = {RACK_ONE: "rack", "rack2": "rack2"}  # each rack's section of a world (its offset)
if set(RACKS) != set(_RACK_SECTIONS):
    raise RuntimeError(f"ops/map.yaml has racks {sorted(RACKS)}; the simulated world builds {sorted(_RACK_SECTIONS)}")
SLOTS: dict[str, Slot] = {
    slot_name(rack, f"{shelf}-{bay}"): Slot(y, top, room, rack, shelf)
    for rack in RACKS
    for shelf, top, room in (("lower", 1.0, 0.80), ("upper", 1.83, 0.46))
    for bay, y in (("left", 0.87), ("middle", 0.0), ("right", -0.87))
}
BAG_SIZES = {"single": (0.125, 0.25, 0.21), "half": (0.125, 0.215, 0.12)}  # half extents (deep, wide, high)
OTHER_KINDS = ("empty", "single", "half", "box")
_HANDLE_REACH = (0.057, 0.052)  # front handle and side handles stick out this far (x, y), m
_HANDLE_TOP = 0.032  # the front handle's top above the bag's top, m
_WALL_CLEARANCE = 0.005


class WorldError(FileFieldError):
    """A world value outside its physical range, or a world that cannot stand in the rack."""


@dataclass(frozen=True)
class Field:
    """One world value: a number in [low, high] (``unit``) or one of ``choices``."""

    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        return values.span(self.low, self.high, unit=self.unit)

    def check(self, value: Any, where: str) -> Any:
        """The value (a number as a float), or :class:`~shared.errors.FieldError` naming ``where``."""
        if self.choices:
            return values.choice(value, where, self.choices)
        return values.number(value, where, low=self.low, high=self.high, unit=self.unit)


# Every world value, by its path in the scenario file's ``world:`` section (``others.<slot>`` and
# ``markers.<id>.<key>`` are per slot and per marker). Ranges are what the rig can physically be.
FIELDS: dict[str, Field] = {
    "rack.dx_m": Field(-0.05, 0.05, "m"),
    "rack.dy_m": Field(-0.05, 0.05, "m"),
    "rack.yaw_deg": Field(-3.0, 3.0, "deg"),
    "rack2.dx_m": Field(-0.05, 0.05, "m"),
    "rack2.dy_m": Field(-0.05, 0.05, "m"),
    "rack2.yaw_deg": Field(-3.0, 3.0, "deg"),
    "bag.slot": Field(choices=tuple(SLOTS)),
    "bag.size": Field(choices=tuple(BAG_SIZES)),
    "bag.sideways_m": Field(-0.2, 0.2, "m (+ = left)"),
    "bag.depth_m": Field(-0.15, 0.3, "m (+ = deeper)"),
    "bag.yaw_deg": Field(-20.0, 20.0, "deg"),
    "bag.mass_kg": Field(1.8, 15.0, "kg"),
    "bag.friction": Field(0.05, 2.0),
    "others": Field(choices=OTHER_KINDS),
    "restraint.buckle_force_n": Field(*BUCKLE_FORCE_RANGE, "N"),
    "restraint.strap_tension_n": Field(*STRAP_TENSION_RANGE, "N"),
    "restraint.cross_z_m": Field(0.03, 0.40, "m above the shelf"),
    "markers.dx_m": Field(-0.01, 0.01, "m"),
    "markers.dy_m": Field(-0.01, 0.01, "m"),
    "markers.rot_deg": Field(-5.0, 5.0, "deg"),
    "sensing.light_intensity": Field(0.2, 2.0),
    "sensing.light_tilt_deg": Field(0.0, 60.0, "deg from straight down"),
    "sensing.light_azimuth_deg": Field(-180.0, 180.0, "deg"),
    "sensing.pixel_noise": Field(0.0, 20.0, "grey levels (std)"),
    "sensing.exposure_gain": Field(0.5, 2.0),
    "sensing.blur_px": Field(0.0, 3.0, "px (Gaussian sigma)"),
    "sensing.encoder_noise_rad": Field(0.0, 0.005, "rad (std)"),
    "sensing.odometry_noise_m": Field(0.0, 0.01, "m (std)"),
}
MARKER_FIELDS = ("dx_m", "dy_m", "rot_deg")


@dataclass(frozen=True)
class RackSpec:
    """A true rack against the map: shifted in x/y (of its layout) and turned about its centre."""

    dx_m: float = 0.0
    dy_m: float = 0.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class BagSpec:
    """The target bag: its slot, its pose in the slot (bay frame), size, mass, friction."""

    slot: str = "lower-middle"
    size: str = "single"
    sideways_m: float = 0.0
    depth_m: float = 0.0
    yaw_deg: float = 0.0
    mass_kg: float = 1.8
    friction: float = 0.2


@dataclass(frozen=True)
class RestraintSection:
    """The restraint as a world file gives it (``cross_z`` m above the shelf: where the band
    crosses; None: the nominal crossing for the bag's size); :meth:`builder_spec` is what the
    restraint's builder takes."""

    buckle_force_n: float = 15.0
    strap_tension_n: float = 12.0
    cross_z: float | None = None

    def builder_spec(self, bag_half: tuple[float, float, float]) -> RestraintSpec:
        """For a bag resting on the shelf: the crossing measured from the bag's centre."""
        cross = nominal_cross_z(bag_half) if self.cross_z is None else self.cross_z - bag_half[2]
        return RestraintSpec(self.buckle_force_n, self.strap_tension_n, cross)


@dataclass(frozen=True)
class MarkerError:
    """A marker printed/stuck off its place, in its own face's plane (marker frame)."""

    dx_m: float = 0.0
    dy_m: float = 0.0
    rot_deg: float = 0.0  # about the face's normal


@dataclass(frozen=True)
class SensingSpec:
    """Light, camera and encoder imperfections (``seed``: of the per-frame noise)."""

    light_intensity: float = 1.0
    light_tilt_deg: float = 16.7
    light_azimuth_deg: float = 0.0
    pixel_noise: float = 0.0
    exposure_gain: float = 1.0
    blur_px: float = 0.0
    encoder_noise_rad: float = 0.0
    odometry_noise_m: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class WorldSpec:
    """One whole world; the defaults are the nominal world."""

    rack: RackSpec = field(default_factory=RackSpec)
    rack2: RackSpec = field(default_factory=RackSpec)
    bag: BagSpec = field(default_factory=BagSpec)
    others: dict[str, str] = field(default_factory=dict)  # slot -> kind, for slots other than the bag's
    restraint: RestraintSection = field(default_factory=RestraintSection)
    markers: dict[int, MarkerError] = field(default_factory=dict)  # marker id -> error
    sensing: SensingSpec = field(default_factory=SensingSpec)

    def rack_of(self, rack: str) -> RackSpec:
        """The offset of ``rack`` (a rack of the map) as built."""
        return getattr(self, _RACK_SECTIONS[rack])

    def to_dict(self) -> dict[str, Any]:
        """The concrete world as :func:`world_from_dict` reads it (JSON-ready)."""
        out = asdict(self)
        out["markers"] = {str(k): asdict(v) for k, v in self.markers.items()}
        cross = out["restraint"].pop("cross_z")
        if cross is not None:
            out["restraint"]["cross_z_m"] = cross
        return out


def world_from_dict(data: Any, source: str = "<world>", prefix: str = "world.") -> WorldSpec:
    """Validate a concrete world (missing values take the nominal world's); refuses a value out
    of :data:`FIELDS` or a bag that does not fit its bay, naming ``source`` and the field."""
    with in_file(source, WorldError):
        return _world(data, prefix)


def _world(data: Any, prefix: str) -> WorldSpec:
    data = values.mapping({} if data is None else data, prefix.rstrip(".") or "world")
    values.known(data, {"rack", "rack2", "bag", "others", "restraint", "markers", "sensing"}, prefix)
    rack = _section(RackSpec, data.get("rack"), "rack", prefix)
    rack2 = _section(RackSpec, data.get("rack2"), "rack2", prefix)
    bag = _section(BagSpec, data.get("bag"), "bag", prefix)
    restraint = _section(RestraintSection, data.get("restraint"), "restraint", prefix, rename={"cross_z": "cross_z_m"})
    sensing = _section(SensingSpec, data.get("sensing"), "sensing", prefix, extra={"seed"})
    others = {}
    for slot, kind in values.mapping(data.get("others") or {}, f"{prefix}others").items():
        if slot not in SLOTS:
            values.fail(f"{prefix}others.{slot}", f"no such slot; slots: {', '.join(SLOTS)}")
        if slot == bag.slot and kind != "empty":
            values.fail(f"{prefix}others.{slot}", f"is the bag's slot ({bag.slot})")
        others[slot] = FIELDS["others"].check(kind, f"{prefix}others.{slot}")
    markers = {}
    for key, err in values.mapping(data.get("markers") or {}, f"{prefix}markers").items():
        try:
            mid = int(key)
        except (TypeError, ValueError):
            values.fail(f"{prefix}markers.{key}", "must be a marker id (an integer)")
        markers[mid] = _section(MarkerError, err, f"markers.{key}", prefix, table="markers")
    spec = WorldSpec(rack, rack2, bag, others, restraint, markers, sensing)
    _check_fit(spec, prefix)
    try:
        restraint.builder_spec(BAG_SIZES[bag.size]).validate(BAG_SIZES[bag.size])
    except ValueError as exc:
        values.fail(f"{prefix}restraint", f"cannot cross a {bag.size} bag so: {exc}")
    return spec


def bag_footprint_y(size: str, yaw_deg: float) -> float:
    """Half the bag's extent across its bay (side handles included) when turned ``yaw_deg``."""
    hx, hy, _ = BAG_SIZES[size]
    yaw = math.radians(abs(yaw_deg))
    return (hy + _HANDLE_REACH[1]) * math.cos(yaw) + (hx + _HANDLE_REACH[0]) * math.sin(yaw)


def bag_front_x(bag: BagSpec) -> float:
    """The bag body's most forward point (bay frame x, map coordinates; handles excluded)."""
    hx, hy, _ = BAG_SIZES[bag.size]
    yaw = math.radians(abs(bag.yaw_deg))
    return SLOT_X + bag.depth_m - hx * math.cos(yaw) - hy * math.sin(yaw)


def _check_fit(spec: WorldSpec, prefix: str) -> None:
    bag = spec.bag
    slot = SLOTS[bag.slot]
    reach = bag_footprint_y(bag.size, bag.yaw_deg)
    room = BAY_HALF_WIDTH - _WALL_CLEARANCE - reach
    if abs(bag.sideways_m) > room:
        values.fail(f"{prefix}bag.sideways_m",
                    f"{bag.sideways_m:+.3f} m puts the {bag.size} bag (yaw {bag.yaw_deg:g} deg) through its bay's "
                    f"wall: must be in [{-room:.3f}, {room:.3f}] m")
    hx, hy, hz = BAG_SIZES[bag.size]
    yaw = math.radians(abs(bag.yaw_deg))
    back = SLOT_X + bag.depth_m + hx * math.cos(yaw) + hy * math.sin(yaw)
    front = bag_front_x(bag) - 0.02  # the strap and its housing stand in front of the bag
    if back > RACK_BACK_X - _WALL_CLEARANCE or front < RACK_FRONT_X:
        lo = RACK_FRONT_X + 0.02 - (bag_front_x(bag) - bag.depth_m)
        hi = RACK_BACK_X - _WALL_CLEARANCE - (back - bag.depth_m)
        values.fail(f"{prefix}bag.depth_m",
                    f"{bag.depth_m:+.3f} m puts the bag (or its strap) outside its bay: must be in [{lo:.3f}, {hi:.3f}] m")
    if 2 * hz + _HANDLE_TOP > slot.headroom - _WALL_CLEARANCE:
        # a bag whose handle presses on the shelf above is clamped in its bay, not standing in it
        values.fail(f"{prefix}bag.size", f"a {bag.size} bag with its front handle does not fit under the shelf "
                    f"above {bag.slot}")
    if spec.restraint.cross_z is not None and spec.restraint.cross_z > 2 * hz - 0.03:
        values.fail(f"{prefix}restraint.cross_z_m",
                    f"{spec.restraint.cross_z:g} m is above the {bag.size} bag's top: must be in "
                    f"[{FIELDS['restraint.cross_z_m'].low:g}, {2 * hz - 0.03:.3f}] m")


def _section(cls: type, raw: Any, name: str, prefix: str, *, rename: dict[str, str] | None = None,
             extra: set[str] = frozenset(), table: str | None = None) -> Any:
    raw = values.mapping({} if raw is None else raw, f"{prefix}{name}")
    rename = rename or {}
    keys = {rename.get(f, f): f for f in cls.__dataclass_fields__ if f not in extra}
    values.known(raw, set(keys) | extra, f"{prefix}{name}.")
    fields: dict[str, Any] = {}
    for key, attr in keys.items():
        if key in raw:
            fields[attr] = FIELDS[f"{table or name}.{key}"].check(raw[key], f"{prefix}{name}.{key}")
    for key in extra & set(raw):
        fields[key] = values.integer(raw[key], f"{prefix}{name}.{key}")
    return cls(**fields)


def _yaw_matrix(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rack_transform(rack: RackSpec, pose: RackPose = RackPose((0.0, 0.0), 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) with p_true = R @ p_map + t: the true rack standing at ``pose`` against the map
    (its offset ``dx_m``, ``dy_m`` along its layout's axes, turned about its centre)."""
    rot = _yaw_matrix(rack.yaw_deg)
    centre = np.array(pose.apply([*RACK_CENTRE, 0.0]))
    return rot, centre - rot @ centre + _yaw_matrix(pose.yaw_deg) @ np.array([rack.dx_m, rack.dy_m, 0.0])


def layout_transform(spec: WorldSpec, rack: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) with p_true = R @ p_layout + t: where the true ``rack`` has a point of the layout."""
    pose = RACKS[rack]
    rot, shift = rack_transform(spec.rack_of(rack), pose)
    r_pose = _yaw_matrix(pose.yaw_deg)
    return rot @ r_pose, rot @ np.array([*pose.position, 0.0]) + shift
