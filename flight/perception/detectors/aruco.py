"""OpenCV ArUco (also AprilTag families, e.g. ``DICT_APRILTAG_36h11``) marker detector.

Corners are first refined by ArUco's AprilTag method, then (``template_refine``) by aligning
the marker's known bit pattern to the image with ECC over a homography: that uses every edge
inside the marker instead of four corners, and on rendered 640x480 frames of a 5 cm marker at
0.6-1.0 m took the corner error from ~0.4-0.8 px to ~0.01-0.09 px (pose error from several mm to
well under 1 mm). The alignment assumes a white quiet zone of at least ``quiet_zone_cells``
cells around the black border; if it fails, or moves a corner implausibly far, the AprilTag
corners are kept. The pose of each marker comes from ``solvePnPGeneric(IPPE_SQUARE)``, which
returns both solutions of the planar ambiguity, best first by reprojection error.

Pixel convention: OpenCV's, the centre of pixel (0, 0) is at (0, 0).
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np

from flight.perception.detectors.base import CameraDetection
from flight.geometry import pose_from_rvec_tvec
from flight.robot.interface import CameraIntrinsics

__all__ = ["ArucoMarkerDetector", "square_corners"]

_REFINE = {
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "none": cv2.aruco.CORNER_REFINE_NONE,
}


def square_corners(size: float) -> np.ndarray:
    """Marker corners in the marker frame (IPPE_SQUARE order: TL, TR, BR, BL; +y up)."""
    h = size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


_CELL_PX = 8  # template resolution: pixels per marker cell
_ECC_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 1e-5)
_ECC_MIN_CORRELATION = 0.8


class ArucoMarkerDetector:
    """Find markers of known size and estimate their poses in the camera optical frame."""

    def __init__(
        self,
        marker_sizes: Mapping[int, float],
        family: str = "DICT_4X4_50",
        corner_refinement: str = "apriltag",
        template_refine: bool = True,
        quiet_zone_cells: float = 1.0,
    ) -> None:
        code = getattr(cv2.aruco, family, None)
        if not family.startswith("DICT_") or not isinstance(code, int):
            raise ValueError(f"unknown ArUco dictionary {family!r} (e.g. DICT_4X4_50, DICT_APRILTAG_36h11)")
        if corner_refinement not in _REFINE:
            raise ValueError(f"corner_refinement must be one of {sorted(_REFINE)}, got {corner_refinement!r}")
        dictionary = cv2.aruco.getPredefinedDictionary(code)
        n_ids = len(dictionary.bytesList)
        bad = sorted(i for i in marker_sizes if not 0 <= i < n_ids)
        if bad:
            raise ValueError(f"marker ids {bad} do not exist in {family} (ids 0..{n_ids - 1})")
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = _REFINE[corner_refinement]
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self._dictionary = dictionary
        self.marker_sizes = dict(marker_sizes)
        self.template_refine = template_refine
        self.quiet_zone_cells = quiet_zone_cells
        self._templates: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _template(self, marker_id: int) -> tuple[np.ndarray, np.ndarray]:
        """The ideal marker image (float32) with its quiet zone, and its square's corners."""
        if marker_id not in self._templates:
            cells = self._dictionary.markerSize + 2
            side = cells * _CELL_PX
            img = cv2.aruco.generateImageMarker(self._dictionary, marker_id, side)
            m = int(round(self.quiet_zone_cells * _CELL_PX))
            img = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=255).astype(np.float32)
            # pixel i spans [i - 0.5, i + 0.5]: the square's edges are at m - 0.5 and m + side - 0.5
            lo, hi = m - 0.5, m + side - 0.5
            corners = np.array([[lo, lo], [hi, lo], [hi, hi], [lo, hi]], np.float32)
            self._templates[marker_id] = (img, corners)
        return self._templates[marker_id]

    def _align(self, gray: np.ndarray, marker_id: int, corners: np.ndarray) -> np.ndarray:
        """Corners refined by ECC alignment of the marker's pattern, or ``corners`` unchanged."""
        template, square = self._template(marker_id)
        h0 = cv2.getPerspectiveTransform(square, corners.astype(np.float32))
        try:
            corr, h = cv2.findTransformECC(
                template, gray, h0.astype(np.float32), cv2.MOTION_HOMOGRAPHY, _ECC_CRITERIA, None, 3
            )
        except cv2.error:
            return corners
        refined = cv2.perspectiveTransform(square[None], h)[0].astype(np.float64)
        side = float(np.mean(np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1)))
        moved = float(np.max(np.linalg.norm(refined - corners, axis=1)))
        if corr < _ECC_MIN_CORRELATION or not np.all(np.isfinite(refined)) or moved > max(2.0, 0.1 * side):
            return corners
        return refined

    def detect(self, image: np.ndarray, intrinsics: CameraIntrinsics) -> list[CameraDetection]:
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _rejected = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        k = intrinsics.matrix()
        gray_f = gray.astype(np.float32) if self.template_refine else None
        out: list[CameraDetection] = []
        for c, marker_id in zip(corners, ids.ravel()):
            size = self.marker_sizes.get(int(marker_id))
            if size is None:  # not in the dictionary: its size, hence its pose, is unknown
                continue
            img = c.reshape(4, 2).astype(np.float64)
            if gray_f is not None:
                img = self._align(gray_f, int(marker_id), img)
            n, rvecs, tvecs, errs = cv2.solvePnPGeneric(
                square_corners(size), img, k, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
            )
            if n == 0:
                continue
            errors = np.ravel(errs) if errs is not None else np.full(n, np.nan)
            order = np.argsort(errors)
            out.append(
                CameraDetection(
                    id=int(marker_id),
                    size=size,
                    candidates=tuple(pose_from_rvec_tvec(rvecs[i], tvecs[i]) for i in order),
                    errors_px=tuple(float(errors[i]) for i in order),
                    corners=img,
                )
            )
        return out
