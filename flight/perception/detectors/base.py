"""What every marker/pose detector gives, and how one is chosen by configuration.

A detector turns one image (with its intrinsics) into marker ids and marker poses in the camera
optical frame. It may return more than one pose candidate per marker (a planar marker seen
face-on has two poses that explain the image almost equally well); the marker detector node
picks one, with the stereo pair or a prior. Detectors that find image corners return them too,
so the node can triangulate across cameras; a learned pose estimator may leave them out.

Configuration: ``detector: aruco`` (a registry name) or ``detector: package.module:Class`` (a
dotted class path), plus ``params:`` passed to the constructor as keywords. Every detector is
constructed as ``Class(marker_sizes={id: edge_m}, family="DICT_...", **params)``.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from flight.robot.interface import CameraIntrinsics, Pose

__all__ = ["CameraDetection", "MarkerDetector", "REGISTRY", "make_detector"]

REGISTRY: dict[str, str] = {
    "aruco": "flight.perception.detectors.aruco:ArucoMarkerDetector",
}


@dataclass(frozen=True)
class CameraDetection:
    """One marker in one image. ``candidates`` are marker-in-camera poses, best first."""

    id: int
    size: float
    candidates: tuple[Pose, ...]
    errors_px: tuple[float, ...]  # RMS reprojection error per candidate (nan if unknown)
    corners: np.ndarray | None = None  # (4, 2) px, marker corners TL, TR, BR, BL


@runtime_checkable
class MarkerDetector(Protocol):
    def detect(self, image: np.ndarray, intrinsics: CameraIntrinsics) -> list[CameraDetection]:
        """Markers of known size in an (H, W, 3) RGB or (H, W) grey image."""
        ...


def _resolve(name: str) -> type:
    path = REGISTRY.get(name, name)
    module_name, sep, attr = path.partition(":")
    if not sep:
        module_name, _, attr = path.rpartition(".")
    if not module_name or not attr:
        raise ValueError(f"detector {name!r}: not a registry name ({', '.join(REGISTRY)}) nor module:Class")
    try:
        cls = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"detector {name!r}: cannot load {path!r}: {exc}") from exc
    return cls


def make_detector(
    config: str | Mapping[str, Any], marker_sizes: Mapping[int, float], family: str
) -> MarkerDetector:
    """Build the configured detector: ``"aruco"`` or ``{"detector": ..., "params": {...}}``."""
    if isinstance(config, str):
        name, params = config, {}
    else:
        if "detector" not in config:
            raise ValueError(f"detector config needs a 'detector' key, got keys {sorted(config)}")
        name, params = config["detector"], dict(config.get("params") or {})
    detector = _resolve(name)(marker_sizes=dict(marker_sizes), family=family, **params)
    if not isinstance(detector, MarkerDetector):
        raise ValueError(f"detector {name!r} has no detect(image, intrinsics) method")
    return detector
