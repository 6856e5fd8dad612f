"""Perception Tasks of the mission: wait for templates, and check what an action did by looking.

They read only what the perception chain publishes (filtered object poses on the flight bus)
and the planning scene it fills: the robot's own senses, never the simulator's truth."""

from __future__ import annotations

from typing import Any

import numpy as np

from flight.perception.messages import MARKERS_TOPIC, MarkerDetections, ObjectPose, object_pose_topic
from flight.taskforce import Event, Param, Task, register_task

__all__ = ["WaitForTemplates", "VerifyMoved"]


def _pose_dict(pose: Any) -> dict[str, list[float]]:
    return {"position": [round(float(v), 4) for v in pose.position],
            "quaternion": [round(float(v), 4) for v in pose.quaternion]}


@register_task("wait_for_templates")
class WaitForTemplates(Task):
    """Done when every named object has a template in the planning scene; after ``timeout_s``
    it asks the operator (retry waits again)."""

    outcomes = ("done", "failed")
    params = (
        Param("objects", list, required=True, doc="object names of the dictionary"),
        Param("timeout_s", float, 15.0, (0.1, 3600.0)),
    )

    def on_start(self, event: Event) -> str | None:
        self._since = self.now
        return None

    def update(self) -> str | None:
        scene = self.services.scene
        missing = [o for o in self.p["objects"] if o not in scene]
        if not missing:
            self.remember(estimates={o: _pose_dict(scene.get(o).pose) for o in self.p["objects"]})
            return "done"
        if self.now - self._since > self.p["timeout_s"]:
            seen = sorted(scene.instances())
            self.request_help(f"no template for {', '.join(missing)} after {self.p['timeout_s']:.0f} s",
                              context={"missing": missing, "seen": seen}, responses=("retry", "skip", "abort"))
        return None


@register_task("verify_moved")
class VerifyMoved(Task):
    """Checks by looking that an object moved (e.g. the strap swung clear, the bag came out).

    The reference is the estimate the step planned with (``Services.estimates[step]``); after
    ``settle_s`` (so the filter window holds only new samples) it compares the newest filtered
    pose. ``vanish_ok``: an object no longer seen while other markers still are counts as moved
    (a released strap swings out of view; a blind camera proves nothing)."""

    outcomes = ("done", "failed")
    params = (
        Param("object", str, required=True),
        Param("step", str, required=True, doc="the step whose planning estimate is the reference"),
        Param("min_move_m", float, 0.05, (0.001, 2.0)),
        Param("axis", list, [], doc="optional unit vector (odom): measure the move along it"),
        Param("settle_s", float, 1.5, (0.0, 60.0)),
        Param("observe_s", float, 4.0, (0.1, 120.0)),
        Param("vanish_ok", bool, False),
    )

    def setup(self) -> None:
        self._latest: ObjectPose | None = None
        self._last_sight = -np.inf  # newest frame in which any marker was seen
        self.services.bus.subscribe(object_pose_topic(self.p["object"]), self._on_pose)
        self.services.bus.subscribe(MARKERS_TOPIC, self._on_markers)

    def _on_pose(self, msg: ObjectPose) -> None:
        self._latest = msg

    def _on_markers(self, msg: MarkerDetections) -> None:
        if msg.detections:
            self._last_sight = max(self._last_sight, msg.stamp)

    def on_start(self, event: Event) -> str | None:
        self._since = self.now
        ref = self.services.estimates.get(self.p["step"], {}).get(self.p["object"])
        if ref is None:
            self.finish("failed", reason="no_reference", detail=f"step {self.p['step']!r} left no estimate")
            return None
        self._ref = np.asarray(ref.position, dtype=float)
        return None

    def _moved(self, pose: ObjectPose) -> float:
        delta = np.asarray(pose.pose.position, dtype=float) - self._ref
        axis = self.p["axis"]
        if axis:
            return float(np.dot(delta, np.asarray(axis, dtype=float) / np.linalg.norm(axis)))
        return float(np.linalg.norm(delta))

    def update(self) -> str | None:
        elapsed = self.now - self._since
        if elapsed < self.p["settle_s"]:
            return None
        fresh = self._latest is not None and self._latest.stamp >= self._since + self.p["settle_s"] * 0.5
        if fresh and self._moved(self._latest) >= self.p["min_move_m"]:
            return "done"
        if elapsed < self.p["settle_s"] + self.p["observe_s"]:
            return None
        if not fresh and self.p["vanish_ok"] and self._last_sight >= self._since + self.p["settle_s"]:
            return "done"
        moved = self._moved(self._latest) if fresh else None
        self.finish("failed", reason="not_moved",
                    detail=(f"{self.p['object']} moved {moved * 100:.1f} cm, expected {self.p['min_move_m'] * 100:.0f} cm"
                            if moved is not None else f"{self.p['object']} not seen since the action"),
                    estimates={self.p["object"]: {"position": [round(float(v), 4) for v in self._ref]}})
        return None
