"""Perception's view in the flight recording: camera frames, markers, filtered poses and the
planning scene's templates (with their collision boxes), as the topics carry them."""

from __future__ import annotations

import numpy as np

from flight.affordance.scene import PlanningScene
from flight.perception.messages import MARKERS_TOPIC, SCENE_REMOVE, SCENE_UPSERT
from flight.recording import FlightRecorder
from flight.robot.interface import Pose
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["record_perception", "template_boxes"]


def record_perception(bus: TopicBus, recorder: FlightRecorder, scene: PlanningScene, clock: Clock) -> None:
    """Record what perception publishes on ``bus`` from now on."""
    bus.subscribe("camera/*", recorder.camera)
    bus.subscribe(MARKERS_TOPIC, lambda m: recorder.markers(m.stamp, m.detections))
    bus.subscribe("object_pose/*", lambda m: recorder.object_pose(m.object, m.pose, m.stamp))
    bus.subscribe(SCENE_UPSERT, lambda m: recorder.template(m.object, m.pose, template_boxes(scene, m.template),
                                                            m.stamp))
    bus.subscribe(SCENE_REMOVE, lambda name: recorder.template_removed(name, clock.now()))


def template_boxes(scene: PlanningScene, template: str) -> list[tuple[np.ndarray, Pose]]:
    """A template's collision boxes (half sizes, pose in the object frame) for the recording."""
    library = scene.library
    if template not in library:
        return []
    return [(np.asarray(s.size, dtype=float), s.pose) for s in library.get(template).collision if s.kind == "box"]
