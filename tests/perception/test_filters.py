"""The paper's filter against a hand computation, and its behaviour with errant samples."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from flight.perception.filters import TrimmedSlerpFilter, iterative_slerp, slerp
from flight.geometry import quat_wxyz, rotation_of


def wxyz(rot: Rotation) -> np.ndarray:
    return quat_wxyz(rot)


# x positions; mean = 26 / 8 = 3.25; distances 2.25 1.25 0.25 0.75 6.75 3.25 0.75 0.25
X = [1.0, 2.0, 3.0, 4.0, 10.0, 0.0, 2.5, 3.5]
# sorted by distance (stable): idx 2, 7 | 3, 6, 1, 0 | 5, 4 -> k = 8 // 4 = 2 dropped each end
MIDDLE = [0, 1, 3, 6]


def samples(angles_deg):
    pos = np.array([[x, 0.5 * x, -1.0] for x in X])
    quats = np.array([wxyz(Rotation.from_euler("z", a, degrees=True)) for a in angles_deg])
    return pos, quats


def test_middle_half_and_position_by_hand():
    pos, quats = samples([0] * 8)
    f = TrimmedSlerpFilter()
    assert list(f.middle(pos)) == MIDDLE
    pose = f(pos, quats)
    # mean of x = 1, 2, 4, 2.5 = 2.375
    np.testing.assert_allclose(pose.position, [2.375, 1.1875, -1.0])


def test_coaxial_rotations_give_the_mean_angle():
    # iterative SLERP about one axis: 10 -> 15 -> 15 + 25/3 -> 25 (the mean of 10, 20, 40, 30)
    pose = TrimmedSlerpFilter()(*samples([10, 20, 99, 40, -50, 77, 30, 88]))
    np.testing.assert_allclose(rotation_of(pose).as_euler("xyz", degrees=True), [0, 0, 25], atol=1e-9)


def test_iterative_slerp_by_hand_on_general_rotations():
    r = [Rotation.from_euler("xyz", e, degrees=True) for e in ([5, -3, 40], [-4, 8, 35], [2, 1, 47])]

    def hand_slerp(a: Rotation, b: Rotation, t: float) -> Rotation:
        return Slerp([0.0, 1.0], Rotation.concatenate([a, b]))([t])[0]

    expected = hand_slerp(hand_slerp(r[0], r[1], 1 / 2), r[2], 1 / 3)
    # the second sample arrives with the opposite sign: q and -q are the same rotation
    q = np.array([wxyz(r[0]), -wxyz(r[1]), wxyz(r[2])])
    got = iterative_slerp(q)
    assert (rotation_of_q(got).inv() * expected).magnitude() < 1e-9
    # and it sits close to the chordal mean for this small spread
    assert (rotation_of_q(got).inv() * Rotation.concatenate(r).mean()).magnitude() < np.radians(0.2)


def rotation_of_q(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def test_slerp_endpoints_and_midpoint():
    a, b = wxyz(Rotation.identity()), wxyz(Rotation.from_euler("x", 90, degrees=True))
    np.testing.assert_allclose(slerp(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(slerp(a, b, 1.0), b, atol=1e-12)
    mid = rotation_of_q(slerp(a, b, 0.5))
    np.testing.assert_allclose(mid.as_euler("xyz", degrees=True), [45, 0, 0], atol=1e-9)


def test_few_samples_keep_all():
    pos = np.array([[0.0, 0, 0], [1.0, 0, 0], [5.0, 0, 0]])
    q = np.tile([1.0, 0, 0, 0], (3, 1))
    assert list(TrimmedSlerpFilter().middle(pos)) == [0, 1, 2]
    np.testing.assert_allclose(TrimmedSlerpFilter()(pos, q).position, [2.0, 0, 0])


def test_twenty_percent_errant_samples_are_trimmed():
    rng = np.random.default_rng(3)
    truth = np.array([0.8, 0.1, 1.0])
    pos = truth + rng.normal(0, 0.0005, (20, 3))
    rots = [Rotation.from_euler("z", 180, degrees=True) * Rotation.from_rotvec(rng.normal(0, 0.003, 3)) for _ in range(20)]
    for i in rng.choice(20, 4, replace=False):  # 20 % errant: 5-20 cm off, turned 10-40 deg
        pos[i] = truth + rng.uniform(0.05, 0.2) * rng.choice([-1, 1], 3)
        rots[i] = rots[i] * Rotation.from_euler("y", rng.uniform(10, 40), degrees=True)
    pose = TrimmedSlerpFilter()(pos, np.array([wxyz(r) for r in rots]))
    assert np.linalg.norm(pose.position - truth) < 0.001
    assert (rotation_of(pose).inv() * Rotation.from_euler("z", 180, degrees=True)).magnitude() < np.radians(0.5)
    plain_mean = pos.mean(axis=0)
    assert np.linalg.norm(plain_mean - truth) > 0.01  # the plain mean would be pulled off


def test_bad_input_refused():
    with pytest.raises(ValueError):
        TrimmedSlerpFilter()(np.zeros((0, 3)), np.zeros((0, 4)))
    with pytest.raises(ValueError):
        TrimmedSlerpFilter()(np.zeros((3, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError):
        TrimmedSlerpFilter(trim_fraction=0.5)
