"""The rack map (``ops/map.yaml``), read and checked once for everyone who needs it.

The map is what the robot and the operator believe of the rack: its ``boxes`` (the planner's
validity checker, the simulated rack as built, the surfaces an operator's click lands on), its
``slots`` (where the robot stands and looks first, what a command's slot may name) and its
``stations`` (named joint postures). The flight, the ground and the harness each turn this plain
data into their own types; a broken map names the file, the field and the rule it breaks.

Layout::

    frame: odom
    boxes:     [{name, size: [x, y, z] full extents (m, > 0), pose: {position: [x, y, z], rpy_deg: [r, p, y]}}]
    stations:  {NAME: {joints: {JOINT: value}, arms: {POSTURE: {JOINT: value}}}}
    slots:     {NAME: {position: [x, y, z], yaw_deg: angle}}

``rpy_deg`` is extrinsic x-y-z (scipy ``"xyz"``), default [0, 0, 0].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shared import values
from shared.errors import FileFieldError, in_file, read_yaml

__all__ = ["MAP_FILE", "MapBox", "MapError", "MapSlot", "RackMap", "load_rack_map", "parse_rack_map"]

MAP_FILE = Path(__file__).resolve().parents[1] / "ops" / "map.yaml"


class MapError(FileFieldError):
    """A rack map that cannot be used; nothing of it has been applied."""


@dataclass(frozen=True)
class MapBox:
    """A box of the rack's static structure, in odom."""

    name: str
    size: tuple[float, float, float]  # full edge lengths, m
    position: tuple[float, float, float]  # centre, m
    rpy_deg: tuple[float, float, float]  # extrinsic x-y-z


@dataclass(frozen=True)
class MapSlot:
    """A bay's open front, centred, on its shelf's top; +x (at ``yaw_deg``) out of the rack."""

    position: tuple[float, float, float]
    yaw_deg: float


@dataclass(frozen=True)
class RackMap:
    """The whole map file."""

    boxes: tuple[MapBox, ...]
    slots: dict[str, MapSlot]
    stations: dict[str, dict[str, float]]  # each posture flattened to {joint: value}


def load_rack_map(path: str | Path = MAP_FILE) -> RackMap:
    """Read and check a map file (:class:`MapError` naming the file and the field)."""
    return parse_rack_map(read_yaml(path, MapError), str(path))


def parse_rack_map(doc: Any, source: str) -> RackMap:
    """Check a parsed map document; the first broken field raises :class:`MapError`."""
    with in_file(source, MapError):
        doc = values.mapping(doc, "(top level)")
        values.known(doc, {"frame", "boxes", "stations", "slots"})
        values.choice(values.required(doc, "frame"), "frame", ("odom",))
        return RackMap(_boxes(values.required(doc, "boxes")), _slots(values.required(doc, "slots")),
                       _stations(doc.get("stations") or {}))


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
