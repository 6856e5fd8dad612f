"""Looking into a slot of the rack and saying what is there: a bag (its estimated pose, and how
sure the robot is of it) or no bag seen.

It reads only what perception publishes (filtered object poses on the flight bus) and the
templates it placed: a bag is an object whose template is a bag's, and it is in the slot when its
estimate lies inside the slot's bay (the map's slot frame), facing out of it. Seeing nothing is an answer, not a
reason to ask for help: a box, or nothing at all, carries no bag's markers."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from flight.geometry import rotation_of
from flight.perception.messages import ObjectPose
from flight.robot.interface import Pose
from flight.task_library.memory import memory_of
from flight.task_library.rack_frames import slot_frame
from flight.task_library.standing import heading_of
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["InspectSlot", "VerifySlotFree", "finding", "in_bay"]

# the bay of a slot in its own frame (origin at the bay's open front on the shelf, +x out of the
# rack): what lies within these bounds of the slot frame is in that slot
BAY_DEPTH_M = (-0.9, 0.2)  # x: from the back panel to a bag drawn a little out
BAY_HALF_WIDTH_M = 0.42  # |y|: between the dividers
BAY_HEIGHT_M = (-0.15, 0.8)  # z: a template frame may sit below a half bag's centre
MAX_TURN_DEG = 30.0  # a bag stands in its bay facing out of it: turned more, an estimate is no bag's


def in_bay(slot_pose: Pose, pose: Pose) -> bool:
    """Whether a bag's estimate ``pose`` (odom) lies in the bay of the slot at ``slot_pose`` and
    faces out of it (a marker misread in a frame's clutter gives an estimate turned anyhow)."""
    x, y, z = rotation_of(slot_pose).inv().apply(np.asarray(pose.position, float) - np.asarray(slot_pose.position, float))
    if not (BAY_DEPTH_M[0] <= x <= BAY_DEPTH_M[1] and abs(y) <= BAY_HALF_WIDTH_M and BAY_HEIGHT_M[0] <= z <= BAY_HEIGHT_M[1]):
        return False
    try:
        turn = math.remainder(heading_of(pose) - heading_of(slot_pose), 2 * math.pi)
    except ValueError:  # tilted off the floor plane
        return False
    return abs(math.degrees(turn)) <= MAX_TURN_DEG


def finding(obj: str, poses: list[ObjectPose]) -> dict[str, Any]:
    """One slot's row from the filtered poses of the bag seen there: the median position, the
    newest heading, how many filtered poses (``sightings``), the most window samples one of them
    used, and ``spread_mm``: the farthest of those poses from the median."""
    positions = np.array([p.pose.position for p in poses], dtype=float)
    middle = np.median(positions, axis=0)
    spread = float(np.max(np.linalg.norm(positions - middle, axis=1)))
    return {"bag": obj, "position": [round(float(v), 4) for v in middle],
            "yaw_deg": round(math.degrees(heading_of(poses[-1].pose)), 1), "sightings": len(poses),
            "samples": max(p.samples for p in poses), "spread_mm": round(spread * 1000, 1)}


@register_task("inspect_slot")
class InspectSlot(Task):
    """Watches perception for ``observe_s`` (after ``settle_s``, so the filter holds only what was
    seen from here) and records the slot's finding in the step memory: the bag whose template
    estimate lies in the slot's bay and was seen most often (at least ``min_sightings`` filtered
    poses), or ``bag: null`` when none was."""

    outcomes = ("done", "failed")
    params = (
        Param("slot", str, required=True, doc="a slot of the map"),
        Param("template", str, "ctb", doc="the template that makes an object a bag"),
        Param("settle_s", float, 1.0, (0.0, 30.0)),
        Param("observe_s", float, 3.0, (0.5, 60.0)),
        Param("min_sightings", int, 3, (1, 1000)),
    )

    def setup(self) -> None:
        self._poses: dict[str, list[ObjectPose]] = {}
        self._since = math.inf
        self.services.bus.subscribe("object_pose/*", self._on_pose)

    def _on_pose(self, msg: ObjectPose) -> None:
        if msg.stamp >= self._since + self.p["settle_s"]:
            self._poses.setdefault(msg.object, []).append(msg)

    def on_start(self, event: ElementEvent) -> str | None:
        self._slot, why = slot_frame(self, self.p["slot"])
        if self._slot is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        self._since, self._poses = self.now, {}
        return None

    def update(self) -> str | None:
        row = self._looked()
        if row is not None:
            memory_of(self).found(self.p["slot"], row)
            self.finish("done", **row)
        return None

    def _looked(self, ignore: tuple[str, ...] = ()) -> dict[str, Any] | None:
        """The slot's row once the robot has looked long enough (None before), ``ignore`` left out."""
        if self.now - self._since < self.p["settle_s"] + self.p["observe_s"]:
            return None
        scene = self.services.scene
        bags = {obj: [p for p in poses if in_bay(self._slot, p.pose)] for obj, poses in self._poses.items()
                if obj in scene and scene.get(obj).template.name == self.p["template"] and obj not in ignore}
        bags = {obj: poses for obj, poses in bags.items() if len(poses) >= self.p["min_sightings"]}
        if not bags:
            return {"bag": None}
        obj = max(bags, key=lambda o: len(bags[o]))
        row = finding(obj, bags[obj])
        if len(bags) > 1:
            row["others"] = sorted(set(bags) - {obj})
        return row


@register_task("verify_slot_free")
class VerifySlotFree(InspectSlot):
    """Checks by looking, before a bag goes in, that slot ``slot`` holds no bag: as
    :class:`InspectSlot` looks, the objects of ``ignore`` (the bag in the hand) left out. A bag
    seen in the bay fails ``slot_occupied`` (its watcher asks the operator: a full bay is never
    pushed into). It sees bags by their markers: an unmarked box is not seen, and the carry into
    the bay is bounded on the wrist force."""

    params = InspectSlot.params + (
        Param("ignore", list, [], doc="objects that are not in the bay whatever perception says (the held bag)"),
    )

    def update(self) -> str | None:
        row = self._looked(tuple(str(o) for o in self.p["ignore"]))
        if row is None:
            return None
        if row["bag"] is not None:
            self.finish("failed", reason="slot_occupied",
                        detail=f"{self.p['slot']} is not free: {row['bag']} seen in its bay at {row['position']} "
                               f"({row['sightings']} sightings); take it out or name another slot (a full bay is "
                               f"never pushed into)", **row)
        else:
            self.finish("done", **row)
        return None
