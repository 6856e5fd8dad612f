"""Rigid-transform helpers on :class:`~flight.robot.interface.Pose` ((w, x, y, z) quaternions).

scipy and OpenCV use other quaternion orders; the conversions live here only, at the boundary.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot.interface import Pose

__all__ = [
    "rotation_of",
    "pose_from_rotation",
    "compose",
    "inverse",
    "pose_from_rvec_tvec",
    "matrix_of",
    "position_error",
    "angle_error",
    "quat_wxyz",
]


def quat_wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def rotation_of(pose: Pose) -> Rotation:
    w, x, y, z = np.asarray(pose.quaternion, dtype=float)
    return Rotation.from_quat([x, y, z, w])


def pose_from_rotation(position: np.ndarray, rot: Rotation) -> Pose:
    return Pose(np.asarray(position, dtype=float).copy(), quat_wxyz(rot))


def compose(a: Pose, b: Pose) -> Pose:
    """``a * b``: the pose ``b`` (expressed in ``a``'s frame) in the frame ``a`` is expressed in."""
    ra = rotation_of(a)
    return pose_from_rotation(np.asarray(a.position) + ra.apply(b.position), ra * rotation_of(b))


def inverse(a: Pose) -> Pose:
    r = rotation_of(a).inv()
    return pose_from_rotation(-r.apply(a.position), r)


def pose_from_rvec_tvec(rvec: np.ndarray, tvec: np.ndarray) -> Pose:
    """OpenCV's (rvec, tvec) (object in camera) as a Pose."""
    return pose_from_rotation(np.ravel(tvec), Rotation.from_rotvec(np.ravel(rvec)))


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
