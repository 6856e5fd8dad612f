"""Messages of the perception chain on the TopicBus (docs/contracts.md, "Flight-side topics").

* ``markers`` -> :class:`MarkerDetections`
* ``object_pose/<object>`` -> :class:`ObjectPose`
* ``scene/upsert`` -> :class:`TemplatePlacement`; ``scene/remove`` -> the object name (str)
"""

from __future__ import annotations

from dataclasses import dataclass

from flight.robot.interface import Pose

__all__ = [
    "MarkerDetection",
    "MarkerDetections",
    "ObjectPose",
    "TemplatePlacement",
    "MARKERS_TOPIC",
    "SCENE_UPSERT",
    "SCENE_REMOVE",
    "object_pose_topic",
    "camera_topic",
]

MARKERS_TOPIC = "markers"
SCENE_UPSERT = "scene/upsert"
SCENE_REMOVE = "scene/remove"


def object_pose_topic(obj: str) -> str:
    return f"object_pose/{obj}"


def camera_topic(camera: str) -> str:
    return f"camera/{camera}"


@dataclass(frozen=True)
class MarkerDetection:
    """One marker seen at one instant: its pose in odom and how it was obtained."""

    id: int
    size: float  # black square edge, m
    pose: Pose  # marker frame in odom
    cameras: tuple[str, ...]  # the cameras whose images gave this pose (2 = stereo)
    reprojection_error_px: float  # RMS over the corners used, px (nan if the detector has none)


@dataclass(frozen=True)
class MarkerDetections:
    """Every marker found in the frame(s) captured at ``stamp`` (mission time)."""

    detections: tuple[MarkerDetection, ...]
    stamp: float


@dataclass(frozen=True)
class ObjectPose:
    """A filtered object pose in odom; ``samples`` is how many window samples the filter used."""

    object: str
    pose: Pose
    stamp: float  # capture time of the newest sample in the window
    samples: int


@dataclass(frozen=True)
class TemplatePlacement:
    """Put (or move) ``template`` for ``object`` at ``pose`` (odom) in the planning scene."""

    object: str
    template: str
    pose: Pose
    stamp: float
