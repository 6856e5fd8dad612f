"""What perception said lately about one object, for the steps that must know whether their
estimate is news: a check that looks whether the object moved, a re-plan that must not plan on
where the object was before a failed contact moved it."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from flight.perception.messages import MARKERS_TOPIC, MarkerDetections, ObjectPose, object_pose_topic

__all__ = ["HISTORY_S", "STEADY_SHARE", "STEADY_WINDOW_S", "Sightings"]

HISTORY_S = 600.0  # how far back the frame record goes (mission s): longer than any step
# An object not seen after an action counts as gone only if, in this window before the action's
# step began, it was seen in at least this share of the frames in which any marker was: a marker
# seen now and then (half covered, at a grazing angle) is not seen afterwards for no reason of
# the action.
STEADY_WINDOW_S = 6.0
STEADY_SHARE = 0.8


class Sightings:
    """What perception has said lately about one object: its newest filtered pose, the newest
    frame in which any marker was seen (so "not seen" can tell a swung-away object from a blind
    camera), and a record of which of those frames saw the object (so "not seen" can also tell
    it from an object that was never seen steadily)."""

    def __init__(self, bus: Any, obj: str) -> None:
        self.latest: ObjectPose | None = None
        self.last_sight = -np.inf
        self._frames: deque[float] = deque()  # stamps of frames in which some marker was seen
        self._poses: deque[float] = deque()  # stamps of this object's filtered poses
        bus.subscribe(object_pose_topic(obj), self._on_pose)
        bus.subscribe(MARKERS_TOPIC, self._on_markers)

    def _on_pose(self, msg: ObjectPose) -> None:
        self.latest = msg
        _append(self._poses, float(msg.stamp))

    def _on_markers(self, msg: MarkerDetections) -> None:
        if msg.detections:
            self.last_sight = max(self.last_sight, msg.stamp)
            _append(self._frames, float(msg.stamp))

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

    def seen_before(self, began: float | None) -> tuple[int, int]:
        """Of the frames in which some marker was seen in the window before ``began``, how many
        saw this object, and how many there were (0 frames: no record, e.g. a flight restarted
        since, or no start time)."""
        if began is None:
            return 0, 0
        frames = [t for t in self._frames if began - STEADY_WINDOW_S <= t < began]
        poses = {t for t in self._poses if began - STEADY_WINDOW_S <= t < began}
        return sum(1 for t in frames if t in poses), len(frames)

    def steady_before(self, began: float | None) -> bool:
        """Whether the object was seen steadily before ``began`` (with no record, it counts as
        steady: the rule of a flight that cannot know)."""
        seen, frames = self.seen_before(began)
        return frames == 0 or seen >= STEADY_SHARE * frames


def _append(stamps: deque[float], t: float) -> None:
    stamps.append(t)
    while stamps and stamps[0] < t - HISTORY_S:
        stamps.popleft()
