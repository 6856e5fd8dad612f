"""The map's named postures (``stations`` of ``ops/map.yaml``): where the robot stands and how it
holds its arms there, each flattened to {joint: value}."""

from __future__ import annotations

from pathlib import Path

import yaml

__all__ = ["MAP_FILE", "load_stations"]

MAP_FILE = Path(__file__).resolve().parents[1] / "ops" / "map.yaml"


def load_stations(path: Path = MAP_FILE) -> dict[str, dict[str, float]]:
    """Named postures of the map file, each flattened to {joint: value}."""
    out: dict[str, dict[str, float]] = {}
    for name, doc in (yaml.safe_load(path.read_text()).get("stations") or {}).items():
        joints = {k: float(v) for k, v in (doc.get("joints") or {}).items()}
        for posture in (doc.get("arms") or {}).values():
            joints.update({k: float(v) for k, v in posture.items()})
        out[name] = joints
    return out
