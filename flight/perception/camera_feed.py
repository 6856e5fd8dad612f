"""The camera feed: captures the robot's cameras at a set rate and publishes ``camera/<name>``.

The flight loop calls :meth:`poll` as often as it likes; a capture happens only when one is due
on the mission clock, so the frame rate is set here, not by the loop, and stays the same at
any clock warp. All cameras are captured at one instant, so stereo frames share a stamp. A
camera that fails to deliver (the robot raises RuntimeError, e.g. a dropout) is skipped for
that instant and counted; the others are still published. ``work`` wraps the publishing, where
the chain's subscribers detect and filter: that is the robot's perception compute (the capture
is the camera's, not the computer's).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext

from flight.perception.messages import camera_topic
from flight.robot.interface import CameraFrame, RobotInterface
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["CameraFeed"]

_log = logging.getLogger(__name__)


class CameraFeed:
    def __init__(
        self,
        robot: RobotInterface,
        bus: TopicBus,
        clock: Clock,
        *,
        cameras: tuple[str, ...] | None = None,
        rate_hz: float = 10.0,
        work: Callable[[], AbstractContextManager[None]] = nullcontext,
    ) -> None:
        if rate_hz <= 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        known = robot.camera_names()
        self.cameras = tuple(cameras) if cameras is not None else tuple(known)
        missing = [c for c in self.cameras if c not in known]
        if missing:
            raise ValueError(f"cameras {missing} not on this robot (it has {list(known)})")
        self.robot = robot
        self.bus = bus
        self.clock = clock
        self.period = 1.0 / rate_hz
        self._next = clock.now()
        self.failures = 0
        self._work = work  # wraps what the robot computes on a frame (not the capture itself)

    def poll(self) -> list[CameraFrame]:
        """Capture and publish every camera if a frame is due; returns the frames published."""
        now = self.clock.now()
        if now < self._next:
            return []
        frames = []
        for camera in self.cameras:
            try:
                frames.append(self.robot.capture(camera))
            except RuntimeError as exc:
                self.failures += 1
                _log.warning("camera %s gave no frame at %.3f: %s", camera, now, exc)
        with self._work():
            for frame in frames:
                self.bus.publish(camera_topic(frame.camera), frame)
        # keep the cadence; after a long gap (the loop stalled) restart it from now
        self._next += self.period
        if self._next <= now:
            self._next = now + self.period
        return frames
