"""What a help request's snapshot was taken with: the camera (intrinsics and its optical frame
in odom, from the robot's own kinematics and odometry) and the templates of the planning scene,
so the operator's station can draw them over the picture and turn a click into a pose.

Only the robot's own knowledge goes in: a template's pose is where the robot believes the
object is (perception's placement and the operator's offset), never the simulator's truth."""

from __future__ import annotations

import cv2
import numpy as np

from flight.affordance.scene import PlanningScene
from flight.geometry import compose
from flight.perception.dictionary import ObjectDictionary
from flight.robot.interface import CameraFrame, Pose
from shared.protocol import CameraView, TemplateShape, TemplateView

__all__ = ["camera_view", "snapshot_jpeg"]


def _pose7(pose: Pose) -> list[float]:
    return [float(v) for v in (*np.asarray(pose.position), *np.asarray(pose.quaternion))]


def camera_view(frame: CameraFrame, scene: PlanningScene, dictionary: ObjectDictionary) -> CameraView:
    """The view of ``frame`` with every object of the dictionary: placed ones with their pose
    and offset, the others (perception never found them) with their geometry only."""
    k = frame.intrinsics
    instances = scene.instances()
    templates = []
    for name, spec in sorted(dictionary.objects.items()):
        inst = instances.get(name)
        template = inst.template if inst is not None else scene.library.get(spec.template)
        offset = scene.offset(name)
        shapes = [TemplateShape(s.kind, [float(v) for v in s.size], _pose7(s.pose)[:3], _pose7(s.pose)[3:])
                  for s in template.collision]
        templates.append(TemplateView(
            name, template.name, _pose7(inst.placed_pose) if inst is not None else None,
            [float(v) for v in (*offset.translation, *offset.rpy_deg)], shapes))
    return CameraView(frame.camera, [k.width, k.height], [k.fx, k.fy, k.cx, k.cy],
                      _pose7(compose(frame.base_in_odom, frame.pose_in_base)), templates)


def snapshot_jpeg(frame: CameraFrame, quality: int) -> bytes | None:
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return data.tobytes() if ok else None
