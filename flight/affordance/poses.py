"""Pose arithmetic on :class:`flight.robot.interface.Pose` (quaternions w, x, y, z).

scipy's Rotation wants (x, y, z, w); the conversion happens here and nowhere else.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot.interface import Pose

__all__ = [
    "rotation_of",
    "pose_from",
    "compose",
    "inverse",
    "pose_from_rpy_deg",
    "pose_error",
    "rot_z",
]


def rotation_of(pose: Pose) -> Rotation:
    w, x, y, z = np.asarray(pose.quaternion, dtype=float)
    return Rotation.from_quat([x, y, z, w])


def pose_from(position: Sequence[float] | np.ndarray, rotation: Rotation) -> Pose:
    x, y, z, w = rotation.as_quat()
    q = np.array([w, x, y, z])
    if q[0] < 0:  # one canonical sign keeps comparisons and logs stable
        q = -q
    return Pose(np.asarray(position, dtype=float).copy(), q)


def compose(a: Pose, b: Pose) -> Pose:
    """``a * b``: ``b`` expressed in ``a``'s frame, returned in ``a``'s parent frame."""
    ra = rotation_of(a)
    return pose_from(np.asarray(a.position) + ra.apply(b.position), ra * rotation_of(b))


def inverse(a: Pose) -> Pose:
    ri = rotation_of(a).inv()
    return pose_from(-ri.apply(a.position), ri)


def pose_from_rpy_deg(position: Sequence[float], rpy_deg: Sequence[float]) -> Pose:
    """Extrinsic x-y-z angles in degrees, as docs/contracts.md writes them (scipy "xyz")."""
    return pose_from(position, Rotation.from_euler("xyz", rpy_deg, degrees=True))


def rot_z(angle: float) -> Pose:
    return pose_from(np.zeros(3), Rotation.from_rotvec([0.0, 0.0, angle]))


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """Position distance (m) and rotation angle (rad) between two poses."""
    dp = float(np.linalg.norm(np.asarray(a.position) - np.asarray(b.position)))
    da = float((rotation_of(a).inv() * rotation_of(b)).magnitude())
    return dp, da
