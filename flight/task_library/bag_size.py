"""How big a bag is, by looking: its template's box standing on the shelf the robot believes.

A bag's template frame sits by its front handle, whatever its size (a half CTB's handle is on
its top, 0.26 m over the shelf; a single CTB's 0.44 m), so the template's box may reach below a
smaller bag's bottom: the shelf under it tells how tall the bag is. Two hooks on the front handle
hold less of a half CTB, which hangs from it more steeply (50 deg), than of a single one."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from flight.affordance.scene import TemplateInstance
from flight.affordance.template import Shape
from flight.robot.interface import Pose
from flight.task_library.rack_frames import slot_frame
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["BagBox", "CheckBagHeight", "bag_box"]


@dataclass(frozen=True)
class BagBox:
    """A bag as the robot sees it: its template ``instance`` (where perception placed it, the
    operator's offset), the template's ``body`` box and the top of the shelf it stands on
    (``shelf_z``, odom)."""

    instance: TemplateInstance
    body: Shape
    shelf_z: float

    @property
    def pose(self) -> Pose:
        """Where the template is (odom): perception's placement with the operator's offset."""
        return self.instance.pose

    @property
    def height(self) -> float:
        """From the shelf to the box's top (m), the bag standing level."""
        return float(self.pose.position[2] + self.body.pose.position[2] + self.body.size[2] - self.shelf_z)

    def seen_at(self, placed: Pose) -> "BagBox":
        """The same bag placed anew by perception (the operator's offset kept)."""
        return dataclasses.replace(self, instance=dataclasses.replace(self.instance, placed_pose=placed))


def bag_box(task: Any, object: str, body: str, slot: str) -> tuple[BagBox | None, str]:
    """The bag ``object`` where its template puts it, its ``body`` box and the ``slot``'s shelf;
    None and why when one of them is missing."""
    scene = task.services.scene
    if object not in scene:
        return None, f"no template for {object} in the scene"
    instance = scene.get(object)
    shapes = {s.name: s for s in instance.template.collision}
    shape = shapes.get(body)
    if shape is None or shape.kind != "box":
        return None, f"the {object} template has no box {body!r} (it has {sorted(shapes)})"
    frame, why = slot_frame(task, slot)
    if frame is None:
        return None, why
    return BagBox(instance, shape, float(frame.position[2])), ""


@register_task("check_bag_height")
class CheckBagHeight(Task):
    """Ends ``tall`` when the ``object`` stands at least ``min_height_m`` over the ``slot``'s shelf,
    else ``short``, with the height seen."""

    outcomes = ("tall", "short", "failed")
    params = (
        Param("slot", str, required=True, doc="the slot whose shelf the bag stands on"),
        Param("object", str, "ctb"),
        Param("body", str, "body", doc="the template's box that is the bag"),
        Param("min_height_m", float, 0.33, (0.0, 2.0), doc="between a half CTB's 0.24 m and a single's 0.42"),
        Param("wait_s", float, 5.0, (0.0, 60.0), doc="how long to wait for the bag's template (a hand over its "
              "markers, perception took it out of the scene)"),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        return None

    def update(self) -> str | None:
        if self.p["object"] not in self.services.scene and self.now - self._since < self.p["wait_s"]:
            return None
        box, why = bag_box(self, self.p["object"], self.p["body"], self.p["slot"])
        if box is None:
            self.finish("failed", reason="no_template" if self.p["object"] not in self.services.scene else "bad_params",
                        detail=why)
            return None
        self.finish("tall" if box.height >= self.p["min_height_m"] else "short", height_m=round(box.height, 3))
        return None
