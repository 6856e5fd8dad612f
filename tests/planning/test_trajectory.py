"""Time parameterization keeps every joint within its velocity and acceleration limits."""

from __future__ import annotations

import numpy as np
import pytest

from flight.planning.trajectory import JointLimits, finite_difference_peaks, sample, time_parameterize


@pytest.mark.parametrize("seed", range(5))
def test_random_paths_respect_limits(seed: int) -> None:
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.uniform(-0.6, 0.6, (6, 7)), axis=0)
    limits = JointLimits(rng.uniform(0.3, 1.5, 7), rng.uniform(0.5, 3.0, 7))
    traj = time_parameterize(tuple(f"j{i}" for i in range(7)), path, limits)
    assert traj.times[0] == 0 and np.all(np.diff(traj.times) > 0)
    np.testing.assert_allclose(traj.positions[0], path[0])
    np.testing.assert_allclose(traj.positions[-1], path[-1])
    vel, acc = finite_difference_peaks(traj.times, traj.positions)
    assert np.all(vel <= limits.velocity * (1 + 1e-6))
    assert np.all(acc <= limits.acceleration * (1 + 1e-6))
    # it is not wastefully slow: some joint comes near a limit
    assert np.max(vel / limits.velocity) > 0.5 or np.max(acc / limits.acceleration) > 0.5
    q, v = sample(traj, float(traj.times[-1]) / 2)
    assert q.shape == (7,) and np.all(np.abs(v) <= limits.velocity * (1 + 1e-6))


def test_single_point_and_bad_limits() -> None:
    traj = time_parameterize(("a",), np.array([[0.3]]), JointLimits(np.ones(1), np.ones(1)))
    assert traj.times.tolist() == [0.0]
    with pytest.raises(ValueError):
        JointLimits(np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match="joints"):
        time_parameterize(("a", "b"), np.zeros((2, 3)), JointLimits(np.ones(2), np.ones(2)))


@pytest.mark.parametrize("span", [1e-4, 0.004, 0.019, 0.021])
def test_short_moves_get_a_finite_rest_to_rest_profile(span: float) -> None:
    # a move under the resampling step (0.02) used to be one piece at rest at both ends: no
    # speed at all, so a duration of ~1e10 s
    limits = JointLimits(np.array([1.0, 0.5]), np.array([2.0, 1.0]))
    path = np.array([[0.3, -0.2], [0.3 + span, -0.2 - span / 2]])
    traj = time_parameterize(("a", "b"), path, limits)
    np.testing.assert_allclose(traj.positions[[0, -1]], path)
    assert len(traj.times) >= 5 and np.all(np.diff(traj.times) > 0)
    vel, acc = finite_difference_peaks(traj.times, traj.positions)
    assert np.all(vel <= limits.velocity * (1 + 1e-6)) and np.all(acc <= limits.acceleration * (1 + 1e-6))
    # near the ideal bang-bang time of the slower joint (b: span/2 at 1 rad/s^2), not wastefully slow
    ideal = 2 * np.sqrt((span / 2) / limits.acceleration[1])
    assert ideal <= traj.times[-1] <= 2.5 * ideal, (traj.times[-1], ideal)
    # it speeds up, then slows down to rest
    speed = np.abs(np.diff(traj.positions[:, 0]) / np.diff(traj.times))
    peak = int(np.argmax(speed))
    assert 0 < peak < len(speed) - 1 and speed[0] < speed[peak] > speed[-1]
