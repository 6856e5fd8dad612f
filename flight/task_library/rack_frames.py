"""Where a rack's slots are as the robot saw them: the map's slot frames carried by the rack's
labels' pose as perception placed them.

The map (:mod:`flight.slots`) says where each slot should be; a rack as built stands off that
by centimetres and a degree or so. A rack with labels (markers on its front, the object named
as the rack, whose frame is the rack's :data:`~shared.rack_map.LABEL_SLOT` frame) is located by
looking: :class:`LocateRack` records the labels' pose in the step memory, and from then on
:func:`slot_frame` gives that rack's slots where the labels put them. A rack not yet seen (or
without labels) has the map's frames: where to stand and look first."""

from __future__ import annotations

from functools import cache
from typing import Any

from flight.geometry import compose, inverse
from flight.robot.interface import Pose
from flight.slots import find_slot
from flight.task_library.affordance import pose_dict
from flight.task_library.memory import memory_of
from flight.taskforce import ElementEvent, Param, Task, register_task
from shared.operator_vocabulary import Action
from shared.rack_map import LABEL_SLOT, load_rack_map, slot_name, split_slot

__all__ = ["LocateRack", "rack_of", "slot_frame", "slot_from_labels"]


@cache
def _rack_names() -> tuple[str, ...]:
    return tuple(load_rack_map().racks)


def rack_of(slot: str) -> str:
    """The rack a slot's name says it is in."""
    return split_slot(slot, _rack_names())[0]


def slot_from_labels(labels_seen: Pose, labels_map: Pose, slot_map: Pose) -> Pose:
    """A slot's frame as the rack's labels seen at ``labels_seen`` place it (the map has the
    labels at ``labels_map`` and the slot at ``slot_map``: the rack moved as one body)."""
    return compose(labels_seen, compose(inverse(labels_map), slot_map))


def slot_frame(task: Any, name: str) -> tuple[Pose | None, str]:
    """The frame of slot ``name``: where its rack's labels, as last located, put it; else the
    map's. None and why for a slot the map does not have."""
    slots = task.services.slots
    slot, why = find_slot(slots, name)
    if slot is None:
        return None, why
    rack = rack_of(name)
    seen = memory_of(task).rack_pose(rack)
    if seen is None:
        return slot, ""
    return slot_from_labels(seen, slots[slot_name(rack, LABEL_SLOT)], slot), ""


@register_task("locate_rack")
class LocateRack(Task):
    """Looks for the labels of the rack of slot ``slot`` and records where they are (the step
    memory; :func:`slot_frame` then places that rack's slots by them). Done at once, by the map,
    for a rack without labels in the object dictionary; after ``timeout_s`` without them it asks
    the operator (``place`` a template for them, ``retry``, ``skip``: go on by the map)."""

    outcomes = ("done", "failed")
    params = (
        Param("slot", str, required=True, doc="a slot of the rack to locate"),
        Param("timeout_s", float, 20.0, (0.1, 3600.0)),
        Param("max_off_m", float, 0.15, (0.01, 2.0), doc="labels seen farther than this from the map's place are "
              "not this rack's"),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        slot, why = find_slot(self.services.slots, self.p["slot"])
        if slot is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        self._rack, self._since = rack_of(self.p["slot"]), self.now
        if not self.services.perception.knows(self._rack):
            self.finish("done", rack=self._rack, by="map")
        return None

    def update(self) -> str | None:
        scene = self.services.scene
        if self._rack in scene:
            seen = scene.get(self._rack).pose
            expected = self.services.slots[slot_name(self._rack, LABEL_SLOT)]
            off = float(sum((a - b) ** 2 for a, b in zip(seen.position, expected.position)) ** 0.5)
            if off > self.p["max_off_m"]:
                self.finish("failed", reason="rack_not_where_mapped",
                            detail=f"{self._rack}'s labels seen {off:.2f} m from where the map has them "
                                   f"(> {self.p['max_off_m']:g} m)", off_m=round(off, 3))
                return None
            memory_of(self).located(self._rack, seen)
            self.finish("done", rack=self._rack, by="labels", off_mm=round(off * 1000, 1), labels=pose_dict(seen))
            return None
        if self.now - self._since > self.p["timeout_s"]:
            self.request_help(f"{self._rack}'s labels not seen after {self.p['timeout_s']:.0f} s",
                              context={"missing": [self._rack], "seen": sorted(scene.instances())},
                              responses=(Action.PLACE, Action.RETRY, Action.SKIP, Action.ABORT))
        return None
