"""Pose filters for the Transform Supervisor: many noisy object-pose samples -> one pose.

A filter is any callable ``(positions (N, 3), quaternions (N, 4) wxyz) -> Pose``; the
supervisor takes one by configuration, so another filter plugs in without touching it.

:class:`TrimmedSlerpFilter` is the paper's filter (section III.B), exactly:

1. the mean position of all N samples;
2. samples ordered by the distance of their position from that mean (stable order for ties);
3. ``k = N // 4`` samples dropped at each end (the top 25 % and the bottom 25 %), leaving the
   middle ``N - 2k`` (for N < 4 nothing is dropped);
4. the filtered position is the plain mean of the middle samples' positions;
5. the filtered rotation interpolates the middle samples' rotations by SLERP. SLERP joins two
   rotations; for more we use *iterative SLERP*, taken in arrival order:
   ``q_1 = r_1``, ``q_k = slerp(q_{k-1}, r_k, 1/k)``, each ``r_k`` first sign-flipped into the
   hemisphere of ``q_{k-1}`` (q and -q are one rotation). This is the running (incremental)
   geodesic mean on SO(3): exact for rotations about one axis (it returns the mean angle), and
   within second order of the Karcher mean for the small spreads of a marker's noise.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from flight.robot.interface import Pose

__all__ = ["PoseFilter", "TrimmedSlerpFilter", "MedianHalfFilter", "slerp", "iterative_slerp"]


class PoseFilter(Protocol):
    def __call__(self, positions: np.ndarray, quaternions: np.ndarray) -> Pose: ...


def slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (shorter arc), ``t`` in [0, 1]."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    dot = min(dot, 1.0)
    theta = np.arccos(dot)
    if theta < 1e-9:
        q = (1.0 - t) * q0 + t * q1
    else:
        q = (np.sin((1.0 - t) * theta) * q0 + np.sin(t * theta) * q1) / np.sin(theta)
    return q / np.linalg.norm(q)


def iterative_slerp(quaternions: np.ndarray) -> np.ndarray:
    """Combine rotations by ``q_k = slerp(q_{k-1}, r_k, 1/k)`` (see the module docstring)."""
    qs = np.asarray(quaternions, dtype=float)
    if qs.ndim != 2 or qs.shape[1] != 4 or len(qs) == 0:
        raise ValueError(f"need an (N>=1, 4) array of quaternions, got shape {qs.shape}")
    q = qs[0] / np.linalg.norm(qs[0])
    for k in range(2, len(qs) + 1):
        q = slerp(q, qs[k - 1] / np.linalg.norm(qs[k - 1]), 1.0 / k)
    return q if q[0] >= 0 else -q


class TrimmedSlerpFilter:
    """The paper's filter: trimmed mean of positions, iterative SLERP of rotations."""

    def __init__(self, trim_fraction: float = 0.25) -> None:
        if not 0.0 <= trim_fraction < 0.5:
            raise ValueError(f"trim_fraction must be in [0, 0.5), got {trim_fraction}")
        self.trim_fraction = trim_fraction

    def middle(self, positions: np.ndarray) -> np.ndarray:
        """Indices (arrival order) of the samples kept after trimming both ends."""
        p = np.asarray(positions, dtype=float)
        n = len(p)
        k = int(n * self.trim_fraction)  # N // 4 for the paper's 25 %
        dist = np.linalg.norm(p - p.mean(axis=0), axis=1)
        order = np.argsort(dist, kind="stable")
        return np.sort(order[k : n - k])

    def __call__(self, positions: np.ndarray, quaternions: np.ndarray) -> Pose:
        p = np.asarray(positions, dtype=float)
        q = np.asarray(quaternions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or q.shape != (len(p), 4):
            raise ValueError(f"need (N, 3) positions and (N, 4) quaternions, got {p.shape}, {q.shape}")
        keep = self.middle(p)
        return Pose(p[keep].mean(axis=0), iterative_slerp(q[keep]))


class MedianHalfFilter:
    """A more robust alternative (not the paper's): keep the half of the samples nearest the
    coordinate-wise *median* position, average their positions, iterative-SLERP their
    rotations. The paper's filter anchors on the mean, so once errant samples exceed a quarter
    of the window (which random 20 % errant detections do in ~1 window of 6) some survive the
    trim; the median anchor tolerates up to half."""

    def __init__(self, keep_fraction: float = 0.5) -> None:
        if not 0.0 < keep_fraction <= 1.0:
            raise ValueError(f"keep_fraction must be in (0, 1], got {keep_fraction}")
        self.keep_fraction = keep_fraction

    def middle(self, positions: np.ndarray) -> np.ndarray:
        p = np.asarray(positions, dtype=float)
        n_keep = max(1, int(np.ceil(len(p) * self.keep_fraction)))
        dist = np.linalg.norm(p - np.median(p, axis=0), axis=1)
        return np.sort(np.argsort(dist, kind="stable")[:n_keep])

    def __call__(self, positions: np.ndarray, quaternions: np.ndarray) -> Pose:
        p = np.asarray(positions, dtype=float)
        q = np.asarray(quaternions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or q.shape != (len(p), 4):
            raise ValueError(f"need (N, 3) positions and (N, 4) quaternions, got {p.shape}, {q.shape}")
        keep = self.middle(p)
        return Pose(p[keep].mean(axis=0), iterative_slerp(q[keep]))
