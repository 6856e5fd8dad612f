"""The map's named postures (``stations`` of ``ops/map.yaml``, read by :mod:`shared.rack_map`):
where the robot stands and how it holds its arms there, each flattened to {joint: value}."""

from __future__ import annotations

from pathlib import Path

from shared.rack_map import MAP_FILE, load_rack_map

__all__ = ["load_stations"]


def load_stations(path: Path = MAP_FILE) -> dict[str, dict[str, float]]:
    """Named postures of the map file, each flattened to {joint: value}."""
    return load_rack_map(path).stations
