"""The rack's slots as the robot believes them: the ``slots`` of ``ops/map.yaml`` (:mod:`shared.rack_map`).

A slot's frame sits at its bay's open front, centred, on the shelf's top, with +x pointing out
of the rack (the objects' convention: the way a bag in it faces). The robot uses it only to
know where to stand and look first; what it works on is what it then sees there.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.robot.interface import Pose
from shared.rack_map import MAP_FILE, load_rack_map

__all__ = ["find_slot", "load_slots"]


def load_slots(path: str | Path = MAP_FILE) -> dict[str, Pose]:
    """Slot frames in odom from the map file (:class:`shared.rack_map.MapError` naming the file and the field)."""
    return {name: pose_from(np.asarray(s.position), Rotation.from_euler("z", s.yaw_deg, degrees=True))
            for name, s in load_rack_map(path).slots.items()}


def find_slot(slots: dict[str, Pose], name: str) -> tuple[Pose | None, str]:
    """The slot's frame, or None and why (naming the slots the map has)."""
    if name in slots:
        return slots[name], ""
    return None, f"no slot {name!r} in the map (slots: {', '.join(sorted(slots))})"
