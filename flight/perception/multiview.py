"""Marker pose from its corners seen by several calibrated cameras (the stereo head).

A single face-on marker has the planar pose ambiguity and its depth rests on a few pixels of
apparent size. With the two head cameras 98 mm apart, minimising the reprojection error of the
marker's four corners in *both* images at once resolves the ambiguity and ties depth to the
disparity. The solver is a damped Gauss-Newton on a small correction of a starting pose
(rotation vector applied on the left, translation added, both in odom), with a numeric
Jacobian: 6 unknowns and 8 residuals per view make it ~1 ms in numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from flight.geometry import inverse, matrix_of, pose_from
from flight.robot.interface import Pose
from scipy.spatial.transform import Rotation

__all__ = ["View", "reprojection_rms", "refine_pose"]

_ITERATIONS = 15
_STEP = np.array([1e-6] * 3 + [1e-7] * 3)


@dataclass(frozen=True)
class View:
    """Corners of one marker in one camera: the camera's optical frame in odom, K, pixels."""

    camera_in_odom: Pose
    k: np.ndarray  # (3, 3)
    corners: np.ndarray  # (4, 2) px


class _Problem:
    def __init__(self, views: list[View], model: np.ndarray) -> None:
        self.model = np.asarray(model, dtype=float)
        self.odom_to_cam = [matrix_of(inverse(v.camera_in_odom)) for v in views]
        self.k = [np.asarray(v.k, dtype=float) for v in views]
        self.observed = np.concatenate([np.asarray(v.corners, dtype=float).ravel() for v in views])

    def residuals(self, r: np.ndarray, t: np.ndarray) -> np.ndarray:
        pts = self.model @ r.T + t
        out = []
        for m, k in zip(self.odom_to_cam, self.k):
            uv = (pts @ m[:3, :3].T + m[:3, 3]) @ k.T
            out.append((uv[:, :2] / uv[:, 2:3]).ravel())
        return np.concatenate(out) - self.observed


def _apply(r0: np.ndarray, t0: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return cv2.Rodrigues(x[:3])[0] @ r0, t0 + x[3:]


def reprojection_rms(views: list[View], marker_in_odom: Pose, model: np.ndarray) -> float:
    """RMS corner distance (px) of ``marker_in_odom`` over all views."""
    m = matrix_of(marker_in_odom)
    res = _Problem(views, model).residuals(m[:3, :3], m[:3, 3])
    return float(np.sqrt(np.mean(np.sum(res.reshape(-1, 2) ** 2, axis=1))))


def refine_pose(views: list[View], start: Pose, model: np.ndarray) -> tuple[Pose, float]:
    """Least-squares marker pose over all views from ``start``; returns (pose, RMS px)."""
    prob = _Problem(views, model)
    m = matrix_of(start)
    r, t = m[:3, :3], m[:3, 3].copy()
    res = prob.residuals(r, t)
    cost = float(res @ res)
    damping = 1e-3
    for _ in range(_ITERATIONS):
        jac = np.empty((len(res), 6))
        for i in range(6):
            dx = np.zeros(6)
            dx[i] = _STEP[i]
            jac[:, i] = (prob.residuals(*_apply(r, t, dx)) - res) / _STEP[i]
        jtj, jtr = jac.T @ jac, jac.T @ res
        while True:
            step = -np.linalg.solve(jtj + damping * np.diag(np.diag(jtj) + 1e-12), jtr)
            r_new, t_new = _apply(r, t, step)
            res_new = prob.residuals(r_new, t_new)
            cost_new = float(res_new @ res_new)
            if cost_new <= cost or damping > 1e6:
                break
            damping *= 10.0
        if cost_new > cost:
            break
        converged = cost - cost_new < 1e-12 * max(cost, 1.0) or float(np.max(np.abs(step))) < 1e-9
        r, t, res, cost = r_new, t_new, res_new, cost_new
        damping = max(damping / 10.0, 1e-7)
        if converged:
            break
    pose = pose_from(t, Rotation.from_matrix(r))
    return pose, float(np.sqrt(cost / (len(res) / 2)))
