"""The rack's slots as the robot believes them: the ``slots`` of ``ops/map.yaml``.

A slot's frame sits at its bay's open front, centred, on the shelf's top, with +x pointing out
of the rack (the objects' convention: the way a bag in it faces). The robot uses it only to
know where to stand and look first; what it works on is what it then sees there.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.robot.interface import Pose
from shared import values
from shared.errors import FileFieldError, in_file

__all__ = ["SlotError", "find_slot", "load_slots", "parse_slots"]


class SlotError(FileFieldError):
    """A slot of the map that is not a name with a position and a yaw."""


def parse_slots(doc: Any, source: str) -> dict[str, Pose]:
    """Slot frames in odom from a parsed map file; a bad entry names the file and the field."""
    raw = doc.get("slots") if isinstance(doc, dict) else None
    if not isinstance(raw, dict) or not raw:
        raise SlotError(source, "slots", "must map slot names to {position: [x, y, z], yaw_deg}")
    out: dict[str, Pose] = {}
    with in_file(source, SlotError):
        for name, entry in raw.items():
            where = f"slots.{name}"
            if not isinstance(entry, dict) or set(entry) != {"position", "yaw_deg"}:
                values.fail(where, "must be {position: [x, y, z], yaw_deg: angle}")
            pos = values.numbers(entry["position"], f"{where}.position", 3, unit="m")
            yaw = values.number(entry["yaw_deg"], f"{where}.yaw_deg", low=-360.0, high=360.0, unit="deg")
            out[str(name)] = pose_from(np.asarray(pos), Rotation.from_euler("z", yaw, degrees=True))
    return out


def load_slots(path: str | Path) -> dict[str, Pose]:
    return parse_slots(yaml.safe_load(Path(path).read_text()), str(path))


def find_slot(slots: dict[str, Pose], name: str) -> tuple[Pose | None, str]:
    """The slot's frame, or None and why (naming the slots the map has)."""
    if name in slots:
        return slots[name], ""
    return None, f"no slot {name!r} in the map (slots: {', '.join(sorted(slots))})"
