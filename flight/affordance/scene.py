"""The planning scene: the template instances perception placed, with the operator's offsets.

It listens on the flight TopicBus: ``scene/upsert`` carries a TemplatePlacement (any object with
``object``, ``template``, ``pose`` in odom and ``stamp``), ``scene/remove`` an object name. The
operator's correction is a pose offset per instance (translation in odom, rotation about the
object's origin with odom axes). It survives re-placements and removals of the same object, so
perception refreshing a pose does not undo the operator, and it is used by every later plan.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, replace
from typing import Any, Callable, Protocol, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from, pose_from_rpy_deg, rotation_of
from flight.affordance.template import Template, TemplateLibrary
from flight.robot.interface import Pose
from shared.operator_vocabulary import MAX_OFFSET_M, MAX_PLACE_M, MAX_ROTATION_DEG

__all__ = ["Offset", "OffsetRejected", "PlacementRejected", "TemplateInstance", "PlanningScene", "UPSERT", "REMOVE"]

UPSERT = "scene/upsert"
REMOVE = "scene/remove"


class _Bus(Protocol):
    def subscribe(self, topic: str, callback: Callable[[Any], None]) -> Any: ...


class OffsetRejected(ValueError):
    """An operator offset outside the range of :mod:`shared.operator_vocabulary`; the scene is left unchanged."""


class PlacementRejected(ValueError):
    """An operator placement refused (bad pose, out of reach, or perception has the object);
    the scene is left unchanged."""


@dataclass(frozen=True)
class Offset:
    translation: np.ndarray  # (3,) m, odom axes
    rpy_deg: np.ndarray  # (3,) extrinsic x-y-z, about the object's origin

    @staticmethod
    def zero() -> "Offset":
        return Offset(np.zeros(3), np.zeros(3))

    @property
    def rotation(self) -> Rotation:
        return Rotation.from_euler("xyz", self.rpy_deg, degrees=True)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.translation))

    @property
    def angle_deg(self) -> float:
        return float(np.rad2deg(self.rotation.magnitude()))


@dataclass(frozen=True)
class TemplateInstance:
    object: str
    template: Template
    placed_pose: Pose  # as perception placed it, odom
    offset: Offset
    stamp: float
    source: str = "perception"  # or "operator": placed by hand where perception saw nothing

    @property
    def pose(self) -> Pose:
        """The pose every plan uses: the placement corrected by the operator's offset."""
        return pose_from(
            np.asarray(self.placed_pose.position) + self.offset.translation,
            self.offset.rotation * rotation_of(self.placed_pose),
        )


class PlanningScene:
    """Template instances by object name; ``version`` changes on every change."""

    def __init__(
        self,
        library: TemplateLibrary,
        bus: _Bus | None = None,
    ) -> None:
        self.library = library
        self._lock = threading.Lock()
        self._instances: dict[str, TemplateInstance] = {}
        self._offsets: dict[str, Offset] = {}
        self._version = 0
        if bus is not None:
            bus.subscribe(UPSERT, self.on_upsert)
            bus.subscribe(REMOVE, self.on_remove)

    # -- bus callbacks ------------------------------------------------------------------
    def on_upsert(self, msg: Any) -> None:
        """Add or move an instance (a TemplatePlacement: object, template, pose, stamp)."""
        template = self.library.get(str(msg.template))  # KeyError names the known templates
        pose = Pose(np.asarray(msg.pose.position, dtype=float), np.asarray(msg.pose.quaternion, dtype=float))
        if pose.position.shape != (3,) or pose.quaternion.shape != (4,) or not np.all(np.isfinite(pose.position)):
            raise ValueError(f"scene/upsert for {msg.object!r}: bad pose {msg.pose!r}")
        norm = float(np.linalg.norm(pose.quaternion))
        if not 0.9 < norm < 1.1:
            raise ValueError(f"scene/upsert for {msg.object!r}: quaternion is not unit ({norm:.3f})")
        pose = Pose(pose.position, pose.quaternion / norm)
        with self._lock:
            self._instances[str(msg.object)] = TemplateInstance(
                str(msg.object), template, pose, self._offsets.get(str(msg.object), Offset.zero()), float(msg.stamp)
            )
            self._version += 1

    def on_remove(self, msg: Any) -> None:
        name = str(getattr(msg, "object", msg))
        with self._lock:
            if self._instances.pop(name, None) is not None:
                self._version += 1

    # -- operator -----------------------------------------------------------------------
    def set_offset(
        self, object: str, translation: Sequence[float] = (0.0, 0.0, 0.0), rpy_deg: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> TemplateInstance:
        """Replace the instance's offset; refused (nothing changed) if out of range."""
        offset = Offset(np.asarray(translation, dtype=float).copy(), np.asarray(rpy_deg, dtype=float).copy())
        if offset.translation.shape != (3,) or offset.rpy_deg.shape != (3,):
            raise OffsetRejected(f"offset for {object!r}: need 3 translations and 3 angles")
        if not (np.all(np.isfinite(offset.translation)) and np.all(np.isfinite(offset.rpy_deg))):
            raise OffsetRejected(f"offset for {object!r}: values must be finite")
        if offset.distance > MAX_OFFSET_M:
            raise OffsetRejected(
                f"offset for {object!r} refused: {offset.distance * 100:.1f} cm exceeds "
                f"{MAX_OFFSET_M * 100:.0f} cm; re-place the template instead"
            )
        if offset.angle_deg > MAX_ROTATION_DEG:
            raise OffsetRejected(
                f"offset for {object!r} refused: {offset.angle_deg:.1f} deg exceeds {MAX_ROTATION_DEG:.0f} deg"
            )
        with self._lock:
            if object not in self._instances:
                raise KeyError(f"no template instance {object!r} in the planning scene; have {sorted(self._instances)}")
            self._offsets[object] = offset
            self._instances[object] = replace(self._instances[object], offset=offset)
            self._version += 1
            return self._instances[object]

    def place(
        self, object: str, template: str, position: Sequence[float], rpy_deg: Sequence[float], stamp: float
    ) -> TemplateInstance:
        """Put a template where the operator sees the object (odom; rpy extrinsic x-y-z, degrees),
        exactly there (no offset). Refused (nothing changed) while perception has a template of
        the object: that one is corrected with an offset instead."""
        pos = np.asarray(position, dtype=float)
        rpy = np.asarray(rpy_deg, dtype=float)
        if pos.shape != (3,) or rpy.shape != (3,):
            raise PlacementRejected(f"placement of {object!r}: need a position (3) and roll, pitch, yaw (3)")
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rpy))):
            raise PlacementRejected(f"placement of {object!r}: values must be finite")
        if float(np.linalg.norm(pos)) > MAX_PLACE_M:
            raise PlacementRejected(f"placement of {object!r} refused: {np.linalg.norm(pos):.2f} m from odom's origin "
                                    f"is beyond the {MAX_PLACE_M:g} m of the work site (metres, odom frame)")
        try:
            tpl = self.library.get(template)
        except KeyError as exc:
            raise PlacementRejected(str(exc).strip("'\"")) from None
        pose = pose_from_rpy_deg(pos, rpy)
        with self._lock:
            if object in self._instances:
                raise PlacementRejected(f"{object!r} has a template from perception: correct it with adjust")
            self._instances[object] = TemplateInstance(object, tpl, pose, Offset.zero(), float(stamp), "operator")
            self._version += 1
            return self._instances[object]

    def adjust(
        self, object: str, translation: Sequence[float] = (0.0, 0.0, 0.0), rpy_deg: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> TemplateInstance:
        """Add a nudge to the current offset (the operator's incremental correction)."""
        current = self.offset(object)
        rot = Rotation.from_euler("xyz", rpy_deg, degrees=True) * current.rotation
        return self.set_offset(
            object, current.translation + np.asarray(translation, dtype=float), rot.as_euler("xyz", degrees=True)
        )

    def offset(self, object: str) -> Offset:
        with self._lock:
            return self._offsets.get(object, Offset.zero())

    # -- readers ------------------------------------------------------------------------
    @property
    def version(self) -> int:
        return self._version

    def get(self, object: str) -> TemplateInstance:
        with self._lock:
            try:
                return self._instances[object]
            except KeyError:
                raise KeyError(f"no template instance {object!r} in the planning scene; have {sorted(self._instances)}") from None

    def instances(self) -> dict[str, TemplateInstance]:
        with self._lock:
            return dict(self._instances)

    def __contains__(self, object: object) -> bool:
        with self._lock:
            return object in self._instances
