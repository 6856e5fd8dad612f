"""The ArUco detector on a synthetic image (a marker warped by a known pose), and detector
selection by configuration."""

import cv2
import numpy as np
import pytest

from flight.perception.detectors import MarkerDetector, make_detector
from flight.perception.detectors.aruco import ArucoMarkerDetector, square_corners
from flight.geometry import angle_error, pose_from, position_error
from flight.robot.interface import CameraIntrinsics
from scipy.spatial.transform import Rotation

K = CameraIntrinsics(640, 480, 580.0, 580.0, 319.5, 239.5)
SIZE = 0.05


def render(truth, marker_id=7, quiet_cells=1.5, supersample=4):
    """Warp the marker image by the homography of ``truth``, drawn at 4x and area-averaged."""
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    side = 600
    cell = side / 6
    q = int(quiet_cells * cell)
    img = cv2.copyMakeBorder(cv2.aruco.generateImageMarker(d, marker_id, side), q, q, q, q, cv2.BORDER_CONSTANT, value=255)
    half = SIZE / 2 * (side + 2 * q) / side
    obj = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
    rvec = truth_rvec(truth)
    img_pts, _ = cv2.projectPoints(obj, rvec, truth.position, K.matrix(), None)
    s = supersample
    # pixel-centre conventions: source pixel i spans [i-0.5, i+0.5]; 4x image pixel j covers (j+0.5)/s - 0.5
    src = np.array([[-0.5, -0.5], [img.shape[1] - 0.5, -0.5], [img.shape[1] - 0.5, img.shape[0] - 0.5], [-0.5, img.shape[0] - 0.5]], np.float32)
    dst = ((img_pts.reshape(4, 2) + 0.5) * s - 0.5).astype(np.float32)
    h = cv2.getPerspectiveTransform(src, dst)
    big = cv2.warpPerspective(img, h, (640 * s, 480 * s), flags=cv2.INTER_AREA, borderValue=90)
    small = cv2.resize(big, (640, 480), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(small, cv2.COLOR_GRAY2RGB)


def truth_rvec(pose):
    w, x, y, z = pose.quaternion
    return Rotation.from_quat([x, y, z, w]).as_rotvec()


def facing(distance, tilt):
    rot = Rotation.from_euler("x", 180, degrees=True) * Rotation.from_euler("xyz", tilt, degrees=True)
    return pose_from(np.array([0.04, -0.02, distance]), rot)


@pytest.mark.parametrize("distance,tilt", [(0.6, (20, 10, 5)), (0.8, (-15, 25, 0)), (1.0, (10, -20, 30))])
def test_pose_of_a_warped_marker(distance, tilt):
    truth = facing(distance, tilt)
    det = ArucoMarkerDetector({7: SIZE})
    found = det.detect(render(truth), K)
    assert [d.id for d in found] == [7]
    d = found[0]
    assert len(d.candidates) == 2 and d.errors_px[0] <= d.errors_px[1]
    true_px, _ = cv2.projectPoints(square_corners(SIZE), truth_rvec(truth), truth.position, K.matrix(), None)
    assert np.max(np.linalg.norm(d.corners - true_px.reshape(4, 2), axis=1)) < 0.15
    assert position_error(d.candidates[0], truth) < 0.003
    assert np.degrees(angle_error(d.candidates[0], truth)) < 1.0


def test_template_refinement_beats_plain_corners():
    truth = facing(0.9, (15, 20, 10))
    image = render(truth)
    true_px, _ = cv2.projectPoints(square_corners(SIZE), truth_rvec(truth), truth.position, K.matrix(), None)

    def corner_error(detector):
        return float(np.mean(np.linalg.norm(detector.detect(image, K)[0].corners - true_px.reshape(4, 2), axis=1)))

    assert corner_error(ArucoMarkerDetector({7: SIZE})) < 0.5 * corner_error(
        ArucoMarkerDetector({7: SIZE}, template_refine=False)
    )


def test_unknown_ids_and_empty_images():
    truth = facing(0.7, (10, 10, 0))
    assert ArucoMarkerDetector({3: SIZE}).detect(render(truth), K) == []  # 7 is not in the dictionary
    assert ArucoMarkerDetector({7: SIZE}).detect(np.full((480, 640, 3), 128, np.uint8), K) == []


def test_detector_by_configuration():
    by_name = make_detector("aruco", {7: SIZE}, "DICT_4X4_50")
    by_path = make_detector(
        {"detector": "flight.perception.detectors.aruco:ArucoMarkerDetector", "params": {"corner_refinement": "subpix"}},
        {7: SIZE},
        "DICT_4X4_50",
    )
    assert isinstance(by_name, MarkerDetector) and isinstance(by_path, ArucoMarkerDetector)
    assert [d.id for d in by_path.detect(render(facing(0.7, (10, 10, 0))), K)] == [7]
    april = make_detector("flight.perception.detectors.aruco.ArucoMarkerDetector", {5: SIZE}, "DICT_APRILTAG_36h11")
    assert isinstance(april, ArucoMarkerDetector)
    with pytest.raises(ValueError, match="cannot load"):
        make_detector("no.such.module:Detector", {7: SIZE}, "DICT_4X4_50")
    with pytest.raises(ValueError, match="registry"):
        make_detector("nonsense", {7: SIZE}, "DICT_4X4_50")
    with pytest.raises(ValueError, match="unknown ArUco dictionary"):
        make_detector("aruco", {7: SIZE}, "DICT_9X9_1")
    with pytest.raises(ValueError, match="do not exist"):
        make_detector("aruco", {70: SIZE}, "DICT_4X4_50")
