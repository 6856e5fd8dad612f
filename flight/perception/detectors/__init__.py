"""Marker/pose detectors behind one protocol (:mod:`.base`); the first is OpenCV ArUco."""

from flight.perception.detectors.base import REGISTRY, CameraDetection, MarkerDetector, make_detector

__all__ = ["CameraDetection", "MarkerDetector", "REGISTRY", "make_detector"]
