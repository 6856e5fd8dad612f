"""Rigid-transform arithmetic on :class:`flight.robot.interface.Pose` ((w, x, y, z) quaternions).

scipy's Rotation wants (x, y, z, w) and OpenCV rotation vectors; the conversions happen here
and nowhere else. Quaternions come out with w >= 0, one canonical sign, so that comparisons
and logs are stable."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot.interface import Pose

__all__ = [
    "quat_wxyz", "rotation_of", "pose_from", "compose", "inverse", "pose_from_rpy_deg", "rot_z",
    "pose_from_rvec_tvec", "matrix_of", "position_error", "angle_error", "pose_error", "tilt_deg",
]


def quat_wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def rotation_of(pose: Pose) -> Rotation:
    w, x, y, z = np.asarray(pose.quaternion, dtype=float)
    return Rotation.from_quat([x, y, z, w])


def pose_from(position: Sequence[float] | np.ndarray, rotation: Rotation) -> Pose:
    return Pose(np.asarray(position, dtype=float).copy(), quat_wxyz(rotation))


def compose(a: Pose, b: Pose) -> Pose:
    """``a * b``: the pose ``b`` (expressed in ``a``'s frame) in the frame ``a`` is expressed in."""
    ra = rotation_of(a)
    return pose_from(np.asarray(a.position) + ra.apply(b.position), ra * rotation_of(b))


def inverse(a: Pose) -> Pose:
    r = rotation_of(a).inv()
    return pose_from(-r.apply(a.position), r)


def pose_from_rpy_deg(position: Sequence[float], rpy_deg: Sequence[float]) -> Pose:
    """Extrinsic x-y-z angles in degrees, as docs/contracts.md writes them (scipy "xyz")."""
    return pose_from(position, Rotation.from_euler("xyz", rpy_deg, degrees=True))


def rot_z(angle: float) -> Pose:
    return pose_from(np.zeros(3), Rotation.from_rotvec([0.0, 0.0, angle]))


def pose_from_rvec_tvec(rvec: np.ndarray, tvec: np.ndarray) -> Pose:
    """OpenCV's (rvec, tvec) (object in camera) as a Pose."""
    return pose_from(np.ravel(tvec), Rotation.from_rotvec(np.ravel(rvec)))


def matrix_of(pose: Pose) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation_of(pose).as_matrix()
    m[:3, 3] = pose.position
    return m


def position_error(a: Pose, b: Pose) -> float:
    return float(np.linalg.norm(np.asarray(a.position) - np.asarray(b.position)))


def angle_error(a: Pose, b: Pose) -> float:
    """Geodesic angle (rad) between the two orientations."""
    return float((rotation_of(a).inv() * rotation_of(b)).magnitude())


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """Position distance (m) and rotation angle (rad) between two poses."""
    return position_error(a, b), angle_error(a, b)


def tilt_deg(quaternion: Sequence[float] | np.ndarray) -> float:
    """How far a body's up axis leans from the vertical (deg), from its (w, x, y, z) quaternion
    (normalised here: an estimate's may be off unit length)."""
    w, x, y, z = (float(v) for v in quaternion)
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + z * z)))))
