"""What perception said lately about one object, for the steps that must know whether their
estimate is news: a check that looks whether the object moved, a re-plan that must not plan on
where the object was before a failed contact moved it."""

from __future__ import annotations

from typing import Any

import numpy as np

from flight.perception.messages import MARKERS_TOPIC, MarkerDetections, ObjectPose, object_pose_topic

__all__ = ["Sightings"]


class Sightings:
    """What perception has said lately about one object: its newest filtered pose, and the
    newest frame in which any marker was seen (so "not seen" can tell a swung-away object
    from a blind camera)."""

    def __init__(self, bus: Any, obj: str) -> None:
        self.latest: ObjectPose | None = None
        self.last_sight = -np.inf
        bus.subscribe(object_pose_topic(obj), self._on_pose)
        bus.subscribe(MARKERS_TOPIC, self._on_markers)

    def _on_pose(self, msg: ObjectPose) -> None:
        self.latest = msg

    def _on_markers(self, msg: MarkerDetections) -> None:
        if msg.detections:
            self.last_sight = max(self.last_sight, msg.stamp)

    @property
    def newest(self) -> float:
        """When the newest filtered pose was captured (-inf: none yet)."""
        return -np.inf if self.latest is None else float(self.latest.stamp)

    def move(self, since: float, ref: np.ndarray, axis: list[float] | None = None) -> float | None:
        """How far the object is from ``ref`` in poses captured after ``since`` (None: not seen)."""
        if self.latest is None or self.latest.stamp < since:
            return None
        delta = np.asarray(self.latest.pose.position, dtype=float) - ref
        if axis:
            return float(np.dot(delta, np.asarray(axis, dtype=float) / np.linalg.norm(axis)))
        return float(np.linalg.norm(delta))

    def vanished(self, since: float) -> bool:
        """Not seen after ``since`` although other markers were."""
        return (self.latest is None or self.latest.stamp < since) and self.last_sight >= since
