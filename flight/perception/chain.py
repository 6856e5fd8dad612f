"""Wiring of the perception chain for the flight app: camera feed -> marker detector node ->
Transform Supervisor -> AT Supervisor, all on one TopicBus.

This module only constructs the pieces from one configuration mapping; they never call each
other, so any one can be built differently (another detector, another filter) or left out and
replaced by something that publishes the same topic. ``work`` wraps the chain's processing
of each frame (the flight's :class:`~flight.compute.ComputeMeter` counts it as computing time).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, nullcontext
from typing import Any

from flight.perception.at_supervisor import ATSupervisor
from flight.perception.camera_feed import CameraFeed
from flight.perception.detectors.base import make_detector
from flight.perception.dictionary import ObjectDictionary
from flight.perception.filters import PoseFilter
from flight.perception.marker_node import MarkerDetectorNode
from flight.perception.transform_supervisor import TransformSupervisor
from flight.robot.interface import RobotInterface
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["PerceptionChain", "DEFAULTS"]

DEFAULTS: dict[str, Any] = {
    "detector": "aruco",  # registry name or module:Class; or {"detector": ..., "params": {...}}
    "cameras": ["head_left", "head_right"],
    "stereo": True,
    "rate_hz": 10.0,
    "filter": "flight.perception.filters:TrimmedSlerpFilter",
    "window": 20,
    "max_age": 1.0,
    "min_samples": 3,
    "stale_after": 2.0,
}


def _filter(path: str) -> PoseFilter:
    module, _, attr = path.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)()
    except (ImportError, AttributeError, TypeError) as exc:
        raise ValueError(f"filter {path!r}: cannot build it: {exc}") from exc


class PerceptionChain:
    """All pieces of the chain; the flight loop calls :meth:`poll` every cycle."""

    def __init__(
        self,
        bus: TopicBus,
        robot: RobotInterface,
        clock: Clock,
        dictionary: ObjectDictionary,
        config: Mapping[str, Any] | None = None,
        work: Callable[[], AbstractContextManager[None]] = nullcontext,
    ) -> None:
        unknown = sorted(set(config or {}) - set(DEFAULTS))
        if unknown:
            raise ValueError(f"unknown perception settings {unknown}; known: {sorted(DEFAULTS)}")
        cfg = {**DEFAULTS, **(config or {})}
        cameras = tuple(cfg["cameras"])
        detector = make_detector(cfg["detector"], dictionary.marker_sizes(), dictionary.aruco_dictionary)
        pose_filter = _filter(cfg["filter"])
        self.feed = CameraFeed(robot, bus, clock, cameras=cameras, rate_hz=float(cfg["rate_hz"]),
                               work=work)
        self.detector_node = MarkerDetectorNode(bus, detector, cameras, stereo=bool(cfg["stereo"]))
        self.transform_supervisor = TransformSupervisor(
            bus, dictionary, pose_filter=pose_filter, window=int(cfg["window"]),
            max_age=float(cfg["max_age"]), min_samples=int(cfg["min_samples"]),
        )
        self.at_supervisor = ATSupervisor(bus, dictionary, clock, stale_after=float(cfg["stale_after"]))
        self._objects = frozenset(dictionary.objects)

    def knows(self, obj: str) -> bool:
        """Whether the object dictionary has ``obj`` (markers perception can place it by)."""
        return obj in self._objects

    def poll(self) -> None:
        """Capture if a frame is due (the rest of the chain runs on it), then expire stale templates."""
        self.feed.poll()
        self.at_supervisor.poll()
