"""The Transform Supervisor (paper, section III.B): marker poses in, filtered object poses out.

It watches ``markers`` for ids the object dictionary knows, applies each marker's static
transform to the object's centre, keeps a window of those object-pose samples per object (the
last ``window`` samples no older than ``max_age`` s before the newest) and publishes the
filtered pose on ``object_pose/<object>`` once the window holds ``min_samples``. The filter is
pluggable (:mod:`.filters`); the default is the paper's trimmed mean + SLERP.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from flight.perception.dictionary import ObjectDictionary
from flight.perception.filters import PoseFilter, TrimmedSlerpFilter
from flight.geometry import compose
from flight.perception.messages import MARKERS_TOPIC, MarkerDetections, ObjectPose, object_pose_topic
from flight.topics import TopicBus

__all__ = ["TransformSupervisor"]


class TransformSupervisor:
    def __init__(
        self,
        bus: TopicBus,
        dictionary: ObjectDictionary,
        *,
        pose_filter: PoseFilter | None = None,
        window: int = 20,
        max_age: float = 1.0,
        min_samples: int = 3,
        input: str = MARKERS_TOPIC,
    ) -> None:
        if window < 1 or min_samples < 1 or min_samples > window or max_age <= 0:
            raise ValueError(f"need 1 <= min_samples <= window and max_age > 0, got {min_samples}, {window}, {max_age}")
        self.bus = bus
        self.dictionary = dictionary
        self.filter: PoseFilter = pose_filter or TrimmedSlerpFilter()
        self.max_age = max_age
        self.min_samples = min_samples
        # per object: (stamp, position (3,), quaternion (4,)) samples, oldest first
        self._windows: dict[str, deque[tuple[float, np.ndarray, np.ndarray]]] = {
            name: deque(maxlen=window) for name in dictionary.objects
        }
        bus.subscribe(input, self._on_markers)

    def _on_markers(self, msg: MarkerDetections) -> None:
        touched: list[str] = []
        for det in msg.detections:
            known = self.dictionary.marker(det.id)
            if known is None:
                continue
            obj, spec = known
            sample = compose(det.pose, spec.object_in_marker)
            self._windows[obj.name].append((msg.stamp, sample.position, sample.quaternion))
            if obj.name not in touched:
                touched.append(obj.name)
        for name in touched:
            self._publish(name, msg.stamp)

    def _publish(self, name: str, stamp: float) -> None:
        win = self._windows[name]
        while win and win[0][0] < stamp - self.max_age:
            win.popleft()
        if len(win) < self.min_samples:
            return
        positions = np.array([s[1] for s in win])
        quaternions = np.array([s[2] for s in win])
        pose = self.filter(positions, quaternions)
        self.bus.publish(object_pose_topic(name), ObjectPose(name, pose, win[-1][0], len(win)))
