"""Head cameras see both objects' markers; OpenCV detects them where they really are."""

from __future__ import annotations


import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.robot.interface import CameraDropout, CameraFrame, Pose
from flight.robot.sim.faults import CameraDropoutFault, MarkerDisplaced, MarkerNoise
from tests.robot.conftest import make_rig
from tests.robot.scripting import go_to_station

_DETECTOR = None


def detect(frame: CameraFrame) -> dict[int, np.ndarray]:
    """Marker id -> marker position in odom (IPPE_SQUARE, AprilTag corner refinement)."""
    global _DETECTOR
    if _DETECTOR is None:
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_APRILTAG
        _DETECTOR = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)
    corners, ids, _ = _DETECTOR.detectMarkers(cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY))
    sizes = {7: 0.06, 8: 0.06, 3: 0.05}
    out = {}
    for c, i in zip(corners, [] if ids is None else ids.ravel()):
        h = sizes[int(i)] / 2
        obj = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=np.float64)
        ok, _, tvec = cv2.solvePnP(obj, c.reshape(4, 2).astype(np.float64), frame.intrinsics.matrix(), None,
                                   flags=cv2.SOLVEPNP_IPPE_SQUARE)
        assert ok
        out[int(i)] = _to_odom(frame, tvec.ravel())
    return out


def _apply(pose: Pose, p: np.ndarray) -> np.ndarray:
    return pose.position + Rotation.from_quat(np.roll(pose.quaternion, -1)).apply(p)


def _to_odom(frame: CameraFrame, p_cam: np.ndarray) -> np.ndarray:
    return _apply(frame.base_in_odom, _apply(frame.pose_in_base, p_cam))


@pytest.fixture(scope="module")
def station_rig():
    rig = make_rig()
    go_to_station(rig.robot)
    yield rig
    rig.sim.close()


def test_both_cameras_see_all_markers_where_they_are(station_rig) -> None:
    rig = station_rig
    for cam in rig.robot.camera_names():
        frame = rig.robot.capture(cam)
        assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
        found = detect(frame)
        assert set(found) == {3, 7, 8}, (cam, sorted(found))
        for mid, pos in found.items():
            err = np.linalg.norm(pos - rig.oracle.marker_pose(mid).position)
            assert err < 0.01, (cam, mid, err)
    # the stereo pair is 98 mm apart, level, looking the same way
    left, right = (rig.robot.capture(c).pose_in_base for c in ("head_left", "head_right"))
    assert np.linalg.norm(left.position - right.position) == pytest.approx(0.0977, abs=1e-4)


def test_camera_dropout_raises_for_its_window() -> None:
    rig = make_rig(faults=(CameraDropoutFault(start_s=0.5, duration_s=0.5, cameras=("head_left",)),))
    rig.robot.capture("head_left")
    rig.robot.advance(0.6)
    with pytest.raises(CameraDropout):
        rig.robot.capture("head_left")
    rig.robot.capture("head_right")
    rig.robot.advance(0.5)
    rig.robot.capture("head_left")
    with pytest.raises(ValueError):
        rig.robot.capture("chest")


def test_a_displaced_marker_is_seen_displaced() -> None:
    rig = make_rig(faults=(MarkerDisplaced(marker_id=3, low_range=(0.02, 0.02)),))
    go_to_station(rig.robot)
    seen = detect(rig.robot.capture("head_left"))[3]
    restraint = rig.oracle.object_pose("restraint").position
    nominal = restraint + np.array([-0.0155, 0.0, 0.035])  # where the dictionary puts marker 3
    assert seen[2] - nominal[2] == pytest.approx(-0.02, abs=0.004)
    assert np.linalg.norm(rig.oracle.marker_pose(3).position - seen) < 0.01


def test_marker_noise_jitters_detections_and_leaves_truth_alone() -> None:
    rig = make_rig(faults=(MarkerNoise(std_m=0.004, share=0.0, seed=3),))
    go_to_station(rig.robot)
    truth = rig.oracle.marker_pose(7).position.copy()
    samples = np.array([detect(rig.robot.capture("head_left"))[7] for _ in range(8)])
    assert samples.std(axis=0).max() > 0.001
    assert np.linalg.norm(rig.oracle.marker_pose(7).position - truth) < 1e-9
