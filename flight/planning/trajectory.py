"""Time parameterization: a joint-space path becomes a timed trajectory within the joint
velocity and acceleration limits.

The path is resampled densely (the controller interpolates linearly between points, so long
segments would mean velocity steps), and a short move into at least ``MIN_SEGMENTS`` pieces (a
single piece would have to start and end at rest: no speed at all, so no finite duration); each
segment gets the fastest constant-acceleration
profile a forward/backward pass allows (rest to rest), with a speed cap at every vertex from
its change of direction. A final check on the finite differences of the result, exactly what
the controller will see, stretches time if any joint would still exceed a limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flight.robot.interface import JointTrajectory

__all__ = ["JointLimits", "MIN_SEGMENTS", "time_parameterize", "resample", "finite_difference_peaks", "sample"]

# Pieces a move is cut into at least: enough for the passes below to shape a rest-to-rest
# speed-up and slow-down however short the move is.
MIN_SEGMENTS = 4


@dataclass(frozen=True)
class JointLimits:
    velocity: np.ndarray  # (n,) rad/s or m/s
    acceleration: np.ndarray  # (n,) rad/s^2 or m/s^2

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.velocity) <= 0) or np.any(np.asarray(self.acceleration) <= 0):
            raise ValueError("joint velocity and acceleration limits must be > 0")


def resample(path: np.ndarray, max_step: float) -> np.ndarray:
    """Insert points so that no joint moves more than ``max_step`` between neighbours; drop
    repeated points."""
    path = np.asarray(path, dtype=float)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        span = float(np.max(np.abs(b - a)))
        if span < 1e-9:
            continue
        k = int(np.ceil(span / max_step))
        for j in range(1, k + 1):
            out.append(a + (b - a) * (j / k))
    return np.array(out)


def finite_difference_peaks(times: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint peak |velocity| and |acceleration| of the piecewise-linear trajectory (rest at
    both ends), as a linearly interpolating controller commands it."""
    dt = np.diff(times)
    w = np.diff(positions, axis=0) / dt[:, None]
    w_ext = np.vstack([np.zeros(positions.shape[1]), w, np.zeros(positions.shape[1])])
    # Accelerations at vertices, over the half-durations around each vertex (ends: half a step).
    half = np.concatenate([[dt[0] / 2], (dt[:-1] + dt[1:]) / 2, [dt[-1] / 2]])
    acc = np.diff(w_ext, axis=0) / half[:, None]
    return np.max(np.abs(w), axis=0), np.max(np.abs(acc), axis=0)


def time_parameterize(
    joint_names: tuple[str, ...],
    path: np.ndarray,
    limits: JointLimits,
    *,
    max_step: float = 0.02,
) -> JointTrajectory:
    """Rest-to-rest timing of ``path`` (M, n) within ``limits``; a single point gives a
    zero-length trajectory of one point."""
    path = np.atleast_2d(np.asarray(path, dtype=float))
    span = float(np.sum(np.max(np.abs(np.diff(path, axis=0)), axis=1))) if len(path) > 1 else 0.0
    q = resample(path, min(max_step, span / MIN_SEGMENTS) if span > 0 else max_step)
    n = q.shape[1]
    if n != len(joint_names) or n != len(limits.velocity):
        raise ValueError(f"path has {n} joints, names {len(joint_names)}, limits {len(limits.velocity)}")
    if len(q) == 1:
        return JointTrajectory(tuple(joint_names), np.zeros(1), q)
    vmax = np.asarray(limits.velocity, dtype=float)
    amax = np.asarray(limits.acceleration, dtype=float)
    d = np.diff(q, axis=0)
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    absu = np.maximum(np.abs(u), 1e-12)
    v_seg = np.min(vmax / absu, axis=1)  # path-speed cap per segment
    a_seg = np.min(amax / absu, axis=1)  # path-acceleration cap per segment
    m = len(q)
    v_lim = np.zeros(m)
    for k in range(1, m - 1):
        du = np.maximum(np.abs(u[k] - u[k - 1]), 1e-12)
        l_near = min(length[k - 1], length[k])
        v_corner = float(np.min(np.sqrt(amax * l_near / du)))
        v_lim[k] = min(v_seg[k - 1], v_seg[k], v_corner)
    v = v_lim.copy()
    for k in range(m - 1):  # forward: how fast can we be, accelerating from the start
        v[k + 1] = min(v[k + 1], np.sqrt(v[k] ** 2 + 2 * a_seg[k] * length[k]))
    for k in range(m - 2, -1, -1):  # backward: able to stop in time
        v[k] = min(v[k], np.sqrt(v[k + 1] ** 2 + 2 * a_seg[k] * length[k]))
    dt = 2 * length / np.maximum(v[:-1] + v[1:], 1e-12)
    times = np.concatenate([[0.0], np.cumsum(dt)])
    vel, acc = finite_difference_peaks(times, q)
    stretch = max(1.0, float(np.max(vel / vmax)), float(np.sqrt(np.max(acc / amax))))
    return JointTrajectory(tuple(joint_names), times * stretch * (1 + 1e-9), q)


def sample(trajectory: JointTrajectory, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Commanded position and velocity at ``t`` s from the start (linear interpolation)."""
    times, pos = trajectory.times, trajectory.positions
    if t <= 0 or len(times) == 1:
        return pos[0].copy(), np.zeros(pos.shape[1])
    if t >= times[-1]:
        return pos[-1].copy(), np.zeros(pos.shape[1])
    k = int(np.searchsorted(times, t, side="right")) - 1
    span = times[k + 1] - times[k]
    a = (t - times[k]) / span
    return pos[k] + a * (pos[k + 1] - pos[k]), (pos[k + 1] - pos[k]) / span
