"""The marker detector node: ``camera/<name>`` frames in, ``markers`` (poses in odom) out.

It runs the configured detector on every frame, puts each marker into odom with the frame's
own ``pose_in_base`` and ``base_in_odom``, and settles the planar pose ambiguity:

* a marker seen by two or more cameras of one capture instant (same stamp) gets the pose that
  minimises the corner reprojection error in all of them (:mod:`.multiview`), started from
  each IPPE candidate; the lower final error wins;
* a marker seen by one camera takes the IPPE candidate with the lower reprojection error
  when it is clearly lower (``ambiguity_ratio``); otherwise the candidate nearest in rotation
  to this marker's last pose (a prior younger than ``prior_max_age`` s), else the lower error.

A stereo pose whose corners still miss by more than ``max_stereo_rms_px`` (RMS) is dropped:
the two images disagree about the marker (a glitch in one of them), so neither can be trusted.

Frames of one instant are grouped by stamp: a group is processed when every listed camera has
delivered, or when a newer frame arrives (a camera that drops out delays nothing).
"""

from __future__ import annotations

import math

import numpy as np

from flight.perception.detectors.aruco import square_corners
from flight.perception.detectors.base import CameraDetection, MarkerDetector
from flight.geometry import angle_error, compose
from flight.perception.messages import MARKERS_TOPIC, MarkerDetection, MarkerDetections, camera_topic
from flight.perception.multiview import View, refine_pose
from flight.robot.interface import CameraFrame, Pose
from flight.topics import TopicBus

__all__ = ["MarkerDetectorNode"]

_SAME_INSTANT_S = 1e-6


class MarkerDetectorNode:
    def __init__(
        self,
        bus: TopicBus,
        detector: MarkerDetector,
        cameras: tuple[str, ...] = ("head_left", "head_right"),
        *,
        stereo: bool = True,
        ambiguity_ratio: float = 3.0,
        prior_max_age: float = 2.0,
        output: str = MARKERS_TOPIC,
        max_stereo_rms_px: float = 1.5,
    ) -> None:
        if not cameras:
            raise ValueError("the marker detector node needs at least one camera")
        self.bus = bus
        self.detector = detector
        self.cameras = tuple(cameras)
        self.stereo = stereo
        self.ambiguity_ratio = ambiguity_ratio
        self.prior_max_age = prior_max_age
        self.output = output
        self.max_stereo_rms_px = max_stereo_rms_px
        self.dropped = 0  # stereo detections refused by the consistency gate
        self._pending: dict[str, CameraFrame] = {}
        self._prior: dict[int, tuple[float, Pose]] = {}
        for cam in self.cameras:
            bus.subscribe(camera_topic(cam), self._on_frame)

    def _on_frame(self, frame: CameraFrame) -> None:
        if self._pending:
            stamp = next(iter(self._pending.values())).stamp
            if abs(frame.stamp - stamp) > _SAME_INSTANT_S or frame.camera in self._pending:
                self._flush()
        self._pending[frame.camera] = frame
        if len(self._pending) == len(self.cameras) or not self.stereo:
            self._flush()

    def _flush(self) -> None:
        frames, self._pending = list(self._pending.values()), {}
        if frames:
            self.process(frames)

    def process(self, frames: list[CameraFrame]) -> MarkerDetections:
        """Detect in frames of one instant, publish and return the markers in odom."""
        stamp = frames[0].stamp
        seen: dict[int, list[tuple[CameraFrame, Pose, CameraDetection]]] = {}
        for frame in frames:
            cam_in_odom = compose(frame.base_in_odom, frame.pose_in_base)
            for det in self.detector.detect(frame.image, frame.intrinsics):
                seen.setdefault(det.id, []).append((frame, cam_in_odom, det))
        out = []
        for marker_id, views in sorted(seen.items()):
            det = self._locate(marker_id, views, stamp)
            if det is None:
                self.dropped += 1
                continue
            out.append(det)
            self._prior[marker_id] = (stamp, det.pose)
        msg = MarkerDetections(tuple(out), stamp)
        self.bus.publish(self.output, msg)
        return msg

    def _locate(
        self, marker_id: int, views: list[tuple[CameraFrame, Pose, CameraDetection]], stamp: float
    ) -> MarkerDetection | None:
        size = views[0][2].size
        with_corners = [(f, c, d) for f, c, d in views if d.corners is not None]
        if self.stereo and len(with_corners) >= 2:
            mv = [View(c, f.intrinsics.matrix(), d.corners) for f, c, d in with_corners]
            model = square_corners(size)
            best: tuple[Pose, float] | None = None
            for _f, cam_in_odom, det in with_corners[:1]:
                for cand in det.candidates:
                    pose, rms = refine_pose(mv, compose(cam_in_odom, cand), model)
                    if best is None or rms < best[1]:
                        best = (pose, rms)
            assert best is not None
            if best[1] > self.max_stereo_rms_px:
                return None
            cams = tuple(f.camera for f, _c, _d in with_corners)
            return MarkerDetection(marker_id, size, best[0], cams, best[1])
        frame, cam_in_odom, det = min(views, key=lambda v: v[2].errors_px[0] if v[2].errors_px else math.inf)
        index = self._choose(marker_id, det, cam_in_odom, stamp)
        err = det.errors_px[index] if det.errors_px else math.nan
        return MarkerDetection(marker_id, size, compose(cam_in_odom, det.candidates[index]), (frame.camera,), err)

    def _choose(self, marker_id: int, det: CameraDetection, cam_in_odom: Pose, stamp: float) -> int:
        if len(det.candidates) < 2:
            return 0
        e0, e1 = det.errors_px[0], det.errors_px[1]
        if np.isfinite(e0) and np.isfinite(e1) and e1 > self.ambiguity_ratio * max(e0, 1e-9):
            return 0
        prior = self._prior.get(marker_id)
        if prior is not None and stamp - prior[0] <= self.prior_max_age:
            angles = [angle_error(compose(cam_in_odom, c), prior[1]) for c in det.candidates]
            return int(np.argmin(angles))
        return 0
