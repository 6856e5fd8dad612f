"""The object dictionary (``ops/objects.yaml``): which marker sits on which object, and where.

Read by the Transform Supervisor (marker -> object centre), the AT Supervisor (object ->
template) and the marker detector (marker sizes). The world uses the same file to place the
markers, so the file is the single truth of the layout; a marker the world moved (a fault) is
exactly what this file cannot know. A malformed file is refused as a whole with
:class:`DictionaryError` naming the file and the field: a half-loaded dictionary would silently
drop objects.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.robot.interface import Pose
from shared import values
from shared.errors import FileFieldError, in_file, read_yaml

__all__ = ["DictionaryError", "MarkerSpec", "ObjectSpec", "ObjectDictionary", "load_dictionary"]

_log = logging.getLogger(__name__)


class DictionaryError(FileFieldError):
    """The object dictionary file is unusable; ``path`` and ``field`` say where."""

    @property
    def path(self) -> str:
        return self.source

    @property
    def field(self) -> str:
        return self.where

    @property
    def reason(self) -> str:
        return self.problem


@dataclass(frozen=True)
class MarkerSpec:
    id: int
    size: float  # black square edge, m
    object_in_marker: Pose  # object centre in the marker frame
    quiet_zone: float | None = None  # white margin around the black square, m (optional key)


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    template: str
    markers: tuple[MarkerSpec, ...]


@dataclass(frozen=True)
class ObjectDictionary:
    aruco_dictionary: str
    objects: Mapping[str, ObjectSpec]
    source: str

    def marker(self, marker_id: int) -> tuple[ObjectSpec, MarkerSpec] | None:
        """The object carrying marker ``marker_id`` and the marker's entry, or None."""
        for obj in self.objects.values():
            for m in obj.markers:
                if m.id == marker_id:
                    return obj, m
        return None

    def marker_sizes(self) -> dict[int, float]:
        return {m.id: m.size for obj in self.objects.values() for m in obj.markers}


def _section(raw: Any, where: str, required: tuple[str, ...], known: tuple[str, ...], src: str) -> dict:
    """A mapping with its required keys; a key it does not know is only warned about."""
    section = values.mapping(raw, where or "(top level)")
    for key in required:
        values.required(section, key, f"{where}." if where else "")
    unknown = sorted(str(k) for k in section if k not in known)
    if unknown:
        _log.warning("%s: %s: ignoring unknown keys %s", src, where or "(top level)", unknown)
    return section


def _marker(raw: Any, where: str, src: str) -> MarkerSpec:
    m = _section(raw, where, ("id", "size", "object_in_marker"), ("id", "size", "object_in_marker", "quiet_zone"), src)
    mid = values.integer(m["id"], f"{where}.id", low=0)
    size = values.number(m["size"], f"{where}.size", low=0.0, high=1.0, open_low=True, open_high=True, unit="m")
    tf_where = f"{where}.object_in_marker"
    tf = _section(m["object_in_marker"], tf_where, ("position", "rpy_deg"), ("position", "rpy_deg"), src)
    position = values.numbers(tf["position"], f"{tf_where}.position", 3)
    rpy = values.numbers(tf["rpy_deg"], f"{tf_where}.rpy_deg", 3)
    quiet = values.number(m["quiet_zone"], f"{where}.quiet_zone", low=0.0, unit="m") if "quiet_zone" in m else None
    return MarkerSpec(mid, size, pose_from(np.array(position), Rotation.from_euler("xyz", rpy, degrees=True)), quiet)


def load_dictionary(path: str | Path) -> ObjectDictionary:
    """Read and validate an object dictionary file; raises :class:`DictionaryError`."""
    src = str(path)
    raw = read_yaml(path, DictionaryError)
    with in_file(src, DictionaryError):
        return _dictionary(raw, src)


def _dictionary(raw: Any, src: str) -> ObjectDictionary:
    top = _section(raw, "", ("aruco_dictionary", "objects"), ("aruco_dictionary", "objects"), src)
    family = values.text(top["aruco_dictionary"], "aruco_dictionary")
    raw_objects = top["objects"]
    if not isinstance(raw_objects, dict) or not raw_objects:
        values.fail("objects", "must be a non-empty mapping of object name -> entry")
    objects: dict[str, ObjectSpec] = {}
    owner: dict[int, str] = {}
    for name, entry in raw_objects.items():
        where = f"objects.{name}"
        values.text(name, where)
        e = _section(entry, where, ("template", "markers"), ("template", "markers"), src)
        template = values.text(e["template"], f"{where}.template")
        raw_markers = e["markers"]
        if not isinstance(raw_markers, list) or not raw_markers:
            values.fail(f"{where}.markers", "must be a non-empty list")
        markers = tuple(_marker(m, f"{where}.markers[{i}]", src) for i, m in enumerate(raw_markers))
        for i, m in enumerate(markers):
            if m.id in owner:
                values.fail(f"{where}.markers[{i}].id", f"marker {m.id} is already used by {owner[m.id]}")
            owner[m.id] = where
        objects[name] = ObjectSpec(name, template, markers)
    return ObjectDictionary(family, objects, src)
