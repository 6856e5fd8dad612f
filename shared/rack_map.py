"""The rack map (``ops/map.yaml``), read and checked once for everyone who needs it.

The map is what the robot and the operator believe of the racks: their ``boxes`` (the planner's
validity checker, the simulated racks as built, the surfaces an operator's click lands on), their
``slots`` (where the robot stands and looks first, what a command's slot may name) and the
``stations`` (named joint postures). The flight, the ground and the harness each turn this plain
data into their own types; a broken map names the file, the field and the rule it breaks.

Every rack is built to one layout, the file's ``boxes`` and ``slots``, written where rack one
(:data:`RACK_ONE`) stands; ``racks`` says where each rack stands: its copy of the layout is turned
``yaw_deg`` about the vertical through the odom origin, then moved by ``position``. The one slot
naming scheme is here (:func:`slot_name`, :func:`split_slot`): rack one's slots keep the
layout's names (``lower-middle``), another rack's carry its name in front (``rack2-lower-middle``);
its boxes are ``rack2/<box>``.

Layout::

    frame: odom
    racks:     {NAME: {position: [x, y], yaw_deg: angle}}   # rack1 first, at [0, 0], 0
    boxes:     [{name, size: [x, y, z] full extents (m, > 0), pose: {position: [x, y, z], rpy_deg: [r, p, y]}}]
    stations:  {NAME: {joints: {JOINT: value}, arms: {POSTURE: {JOINT: value}}}}
    slots:     {NAME: {position: [x, y, z], yaw_deg: angle}}

``rpy_deg`` is extrinsic x-y-z (scipy ``"xyz"``), default [0, 0, 0].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shared import values
from shared.errors import FileFieldError, in_file, read_yaml

__all__ = ["LABEL_SLOT", "MAP_FILE", "RACK_ONE", "MapBox", "MapError", "MapSlot", "RackMap", "RackPose", "box_name", "load_rack_map",
           "parse_rack_map", "slot_name", "split_slot"]

MAP_FILE = Path(__file__).resolve().parents[1] / "ops" / "map.yaml"
RACK_ONE = "rack1"  # the rack the layout is written at: its slots and boxes keep the layout's names
# a rack's labels (the markers on its front, ops/objects.yaml's object named as the rack) have
# this layout slot's frame as their object frame: seen, they place the rack's every slot
LABEL_SLOT = "lower-middle"


class MapError(FileFieldError):
    """A rack map that cannot be used; nothing of it has been applied."""


@dataclass(frozen=True)
class MapBox:
    """A box of a rack's static structure, in odom."""

    name: str
    size: tuple[float, float, float]  # full edge lengths, m
    position: tuple[float, float, float]  # centre, m
    rpy_deg: tuple[float, float, float]  # extrinsic x-y-z
    rack: str = RACK_ONE


@dataclass(frozen=True)
class MapSlot:
    """A bay's open front, centred, on its shelf's top; +x (at ``yaw_deg``) out of the rack."""

    position: tuple[float, float, float]
    yaw_deg: float
    rack: str = RACK_ONE
    layout: str = ""  # the layout's name of this slot (``lower-middle``)


@dataclass(frozen=True)
class RackPose:
    """Where a rack stands: the layout turned ``yaw_deg`` about the odom origin's vertical, then
    moved by ``position`` (x, y)."""

    position: tuple[float, float]
    yaw_deg: float

    def apply(self, point: tuple[float, float, float] | list[float]) -> tuple[float, float, float]:
        """A point of the layout where this rack has it (odom)."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        x, y, z = (float(v) for v in point)
        return (round(c * x - s * y + self.position[0], 9), round(s * x + c * y + self.position[1], 9), z)


@dataclass(frozen=True)
class RackMap:
    """The whole map file, every rack's copy of the layout in odom."""

    boxes: tuple[MapBox, ...]
    slots: dict[str, MapSlot]
    stations: dict[str, dict[str, float]]  # each posture flattened to {joint: value}
    racks: dict[str, RackPose]
    layout_slots: tuple[str, ...] = ()  # the layout's slot names, as the file gives them


def slot_name(rack: str, layout_slot: str) -> str:
    """The one name of ``layout_slot`` of ``rack``: the layout's for rack one, else prefixed."""
    return layout_slot if rack == RACK_ONE else f"{rack}-{layout_slot}"


def split_slot(name: str, racks: Any) -> tuple[str, str]:
    """(rack, layout slot) of a slot's name, for the rack names ``racks``."""
    for rack in racks:
        if rack != RACK_ONE and name.startswith(f"{rack}-"):
            return rack, name[len(rack) + 1:]
    return RACK_ONE, name


def box_name(rack: str, layout_box: str) -> str:
    """The one name of ``layout_box`` of ``rack``: the layout's for rack one, else ``rack/box``."""
    return layout_box if rack == RACK_ONE else f"{rack}/{layout_box}"


def load_rack_map(path: str | Path = MAP_FILE) -> RackMap:
    """Read and check a map file (:class:`MapError` naming the file and the field)."""
    return parse_rack_map(read_yaml(path, MapError), str(path))


def parse_rack_map(doc: Any, source: str) -> RackMap:
    """Check a parsed map document; the first broken field raises :class:`MapError`."""
    with in_file(source, MapError):
        doc = values.mapping(doc, "(top level)")
        values.known(doc, {"frame", "racks", "boxes", "stations", "slots"})
        values.choice(values.required(doc, "frame"), "frame", ("odom",))
        racks = _racks(doc.get("racks") or {RACK_ONE: {"position": [0.0, 0.0], "yaw_deg": 0.0}})
        boxes, slots = _boxes(values.required(doc, "boxes")), _slots(values.required(doc, "slots"))
        for name in slots:
            if split_slot(name, racks)[0] != RACK_ONE:
                values.fail(f"slots.{name}", f"a layout slot may not start with a rack's name ({', '.join(racks)})")
        return RackMap(tuple(_placed_box(b, rack, pose) for rack, pose in racks.items() for b in boxes),
                       {slot_name(rack, n): _placed_slot(s, rack, pose, n) for rack, pose in racks.items()
                        for n, s in slots.items()},
                       _stations(doc.get("stations") or {}), racks, tuple(slots))


def _racks(raw: Any) -> dict[str, RackPose]:
    out = {}
    for name, entry in values.mapping(raw, "racks").items():
        where = f"racks.{name}"
        if not isinstance(name, str) or not name.isidentifier():
            values.fail(where, "a rack's name is a word (letters, digits, _)")
        values.known(values.mapping(entry, where), {"position", "yaw_deg"}, f"{where}.")
        position = values.numbers(values.required(entry, "position", f"{where}."), f"{where}.position", 2, unit="m")
        yaw = values.number(values.required(entry, "yaw_deg", f"{where}."), f"{where}.yaw_deg", low=-360.0,
                            high=360.0, unit="deg")
        out[name] = RackPose(tuple(position), yaw)  # type: ignore[arg-type]
    first = next(iter(out), None)
    if first != RACK_ONE or out[RACK_ONE] != RackPose((0.0, 0.0), 0.0):
        values.fail("racks", f"must start with {RACK_ONE} at position [0, 0], yaw_deg 0: the layout is written "
                             f"where it stands")
    return out


def _placed_box(box: MapBox, rack: str, pose: RackPose) -> MapBox:
    roll, pitch, yaw = box.rpy_deg
    return MapBox(box_name(rack, box.name), box.size, pose.apply(box.position),
                  (roll, pitch, math.remainder(yaw + pose.yaw_deg, 360.0)), rack)


def _placed_slot(slot: MapSlot, rack: str, pose: RackPose, layout: str) -> MapSlot:
    return MapSlot(pose.apply(slot.position), math.remainder(slot.yaw_deg + pose.yaw_deg, 360.0), rack, layout)


def _boxes(raw: Any) -> tuple[MapBox, ...]:
    if not isinstance(raw, list) or not raw:
        values.fail("boxes", f"must be a non-empty list of {{name, size, pose}}, got {values.shown(raw)}")
    out = []
    for i, box in enumerate(raw):
        where = f"boxes[{i}]"
        values.known(values.mapping(box, where), {"name", "size", "pose"}, f"{where}.")
        name = values.text(values.required(box, "name", f"{where}."), f"{where}.name")
        size = values.numbers(values.required(box, "size", f"{where}."), f"{where}.size", 3, low=0.0, open_low=True,
                              unit="m")
        pose = values.mapping(values.required(box, "pose", f"{where}."), f"{where}.pose")
        values.known(pose, {"position", "rpy_deg"}, f"{where}.pose.")
        position = values.numbers(values.required(pose, "position", f"{where}.pose."), f"{where}.pose.position", 3,
                                  unit="m")
        rpy = values.numbers(pose.get("rpy_deg", [0, 0, 0]), f"{where}.pose.rpy_deg", 3, low=-360.0, high=360.0,
                             unit="deg")
        out.append(MapBox(name, tuple(size), tuple(position), tuple(rpy)))  # type: ignore[arg-type]
    return tuple(out)


def _slots(raw: Any) -> dict[str, MapSlot]:
    if not isinstance(raw, dict) or not raw:
        values.fail("slots", "must map slot names to {position: [x, y, z], yaw_deg}")
    out = {}
    for name, entry in raw.items():
        where = f"slots.{name}"
        if not isinstance(entry, dict) or set(entry) != {"position", "yaw_deg"}:
            values.fail(where, "must be {position: [x, y, z], yaw_deg: angle}")
        position = values.numbers(entry["position"], f"{where}.position", 3, unit="m")
        yaw = values.number(entry["yaw_deg"], f"{where}.yaw_deg", low=-360.0, high=360.0, unit="deg")
        out[str(name)] = MapSlot(tuple(position), yaw)  # type: ignore[arg-type]
    return out


def _stations(raw: Any) -> dict[str, dict[str, float]]:
    out = {}
    for name, entry in values.mapping(raw, "stations").items():
        where = f"stations.{name}"
        values.known(values.mapping(entry, where), {"joints", "arms"}, f"{where}.")
        joints = _joints(entry.get("joints") or {}, f"{where}.joints")
        for posture, body in values.mapping(entry.get("arms") or {}, f"{where}.arms").items():
            joints.update(_joints(body, f"{where}.arms.{posture}"))
        out[str(name)] = joints
    return out


def _joints(raw: Any, where: str) -> dict[str, float]:
    return {str(k): values.number(v, f"{where}.{k}") for k, v in values.mapping(raw, where).items()}
