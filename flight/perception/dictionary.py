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
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.robot.interface import Pose
from shared.errors import FileFieldError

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


class _Reader:
    """Typed field access that turns every problem into a DictionaryError with a field path."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, field: str, reason: str) -> DictionaryError:
        return DictionaryError(self.path, field, reason)

    def mapping(self, value: Any, field: str, required: tuple[str, ...], known: tuple[str, ...]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(field, f"must be a mapping, got {type(value).__name__}")
        for key in required:
            if key not in value:
                raise self.fail(f"{field}.{key}" if field else key, "missing")
        unknown = sorted(str(k) for k in value if k not in known)
        if unknown:
            _log.warning("%s: %s: ignoring unknown keys %s", self.path, field or "<top>", unknown)
        return value

    def string(self, value: Any, field: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(field, f"must be a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(field, f"must be a finite number, got {value!r}")
        return float(value)

    def vector3(self, value: Any, field: str) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise self.fail(field, f"must be a list of 3 numbers, got {value!r}")
        return np.array([self.number(v, f"{field}[{i}]") for i, v in enumerate(value)])


def _marker(r: _Reader, raw: Any, field: str) -> MarkerSpec:
    m = r.mapping(raw, field, ("id", "size", "object_in_marker"), ("id", "size", "object_in_marker", "quiet_zone"))
    mid = m["id"]
    if isinstance(mid, bool) or not isinstance(mid, int) or mid < 0:
        raise r.fail(f"{field}.id", f"must be an integer >= 0, got {mid!r}")
    size = r.number(m["size"], f"{field}.size")
    if not 0.0 < size < 1.0:
        raise r.fail(f"{field}.size", f"must be in (0, 1) m, got {size}")
    tf_field = f"{field}.object_in_marker"
    tf = r.mapping(m["object_in_marker"], tf_field, ("position", "rpy_deg"), ("position", "rpy_deg"))
    position = r.vector3(tf["position"], f"{tf_field}.position")
    rpy = r.vector3(tf["rpy_deg"], f"{tf_field}.rpy_deg")
    quiet = None
    if "quiet_zone" in m:
        quiet = r.number(m["quiet_zone"], f"{field}.quiet_zone")
        if quiet < 0:
            raise r.fail(f"{field}.quiet_zone", f"must be >= 0 m, got {quiet}")
    return MarkerSpec(mid, size, pose_from(position, Rotation.from_euler("xyz", rpy, degrees=True)), quiet)


def load_dictionary(path: str | Path) -> ObjectDictionary:
    """Read and validate an object dictionary file; raises :class:`DictionaryError`."""
    src = str(path)
    r = _Reader(src)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise r.fail("<file>", f"cannot read: {exc.strerror or exc}") from exc
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise r.fail("<file>", f"not valid YAML: {exc}") from exc
    top = r.mapping(raw, "", ("aruco_dictionary", "objects"), ("aruco_dictionary", "objects"))
    family = r.string(top["aruco_dictionary"], "aruco_dictionary")
    raw_objects = top["objects"]
    if not isinstance(raw_objects, dict) or not raw_objects:
        raise r.fail("objects", "must be a non-empty mapping of object name -> entry")
    objects: dict[str, ObjectSpec] = {}
    owner: dict[int, str] = {}
    for name, entry in raw_objects.items():
        field = f"objects.{name}"
        r.string(name, field)
        e = r.mapping(entry, field, ("template", "markers"), ("template", "markers"))
        template = r.string(e["template"], f"{field}.template")
        raw_markers = e["markers"]
        if not isinstance(raw_markers, list) or not raw_markers:
            raise r.fail(f"{field}.markers", "must be a non-empty list")
        markers = tuple(_marker(r, m, f"{field}.markers[{i}]") for i, m in enumerate(raw_markers))
        for i, m in enumerate(markers):
            if m.id in owner:
                raise r.fail(f"{field}.markers[{i}].id", f"marker {m.id} is already used by {owner[m.id]}")
            owner[m.id] = field
        objects[name] = ObjectSpec(name, template, markers)
    return ObjectDictionary(family, objects, src)
