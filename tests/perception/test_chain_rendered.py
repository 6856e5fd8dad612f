"""The whole chain on rendered frames: camera feed -> detector node -> Transform Supervisor ->
AT Supervisor, on one TopicBus, driven by a ManualClock. Truth is known only to the test."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.perception.chain import PerceptionChain
from flight.perception.dictionary import load_dictionary
from flight.perception.filters import MedianHalfFilter, TrimmedSlerpFilter
from flight.perception.geometry import angle_error, compose, inverse, pose_from_rotation, position_error
from flight.perception.messages import MarkerDetection, MarkerDetections, ObjectPose
from flight.perception.detectors import make_detector
from flight.perception.marker_node import MarkerDetectorNode
from flight.perception.transform_supervisor import TransformSupervisor
from flight.perception.camera_feed import CameraFeed
from flight.robot.interface import Pose
from flight.topics import TopicBus
from shared.clock import ManualClock
from tests.perception.mini_world import MiniWorld

# marker axes in the object frame for a marker on the front face: x_m = y_o (the robot's right
# in a right-handed object frame with +x out of the face and +z up), y_m = z_o, z_m = x_o
_FACE = Rotation.from_matrix(np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float))


def _entry(marker_id: int, size: float, at: list[float]) -> str:
    inv = _FACE.inv()
    pos = -inv.apply(at)
    with warnings.catch_warnings():  # the face rotation is at gimbal lock; the angles still represent it
        warnings.simplefilter("ignore", UserWarning)
        rpy = inv.as_euler("xyz", degrees=True)
    assert (Rotation.from_euler("xyz", rpy, degrees=True).inv() * inv).magnitude() < 1e-9
    return (f"      - {{id: {marker_id}, size: {size}, object_in_marker: "
            f"{{position: [{pos[0]:.6f}, {pos[1]:.6f}, {pos[2]:.6f}], rpy_deg: [{rpy[0]:.6f}, {rpy[1]:.6f}, {rpy[2]:.6f}]}}}}\n")


YAML = (
    "aruco_dictionary: DICT_4X4_50\nobjects:\n  ctb:\n    template: ctb\n    markers:\n"
    + _entry(7, 0.05, [0.125, 0.1, 0.1]).replace("      ", "      ", 1)
    + _entry(8, 0.05, [0.125, -0.1, 0.1])
    + "  restraint:\n    template: restraint_buckle\n    markers:\n"
    + _entry(3, 0.04, [0.015, 0.0, 0.0])
)

HEAD = pose_from_rotation(  # left optical frame in odom: looking along +x, 15 deg down
    np.array([0.0, 0.049, 1.4]),
    Rotation.from_matrix(np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)) * Rotation.from_euler("x", -15, degrees=True),
)


def object_pose(distance: float, lateral: float = 0.0, yaw_deg: float = 0.0, kind: str = "ctb") -> Pose:
    """Object in odom with its front face ``distance`` ahead of the head, facing the robot."""
    depth = 0.125 if kind == "ctb" else 0.015
    z = 1.4 - np.tan(np.radians(15)) * distance - (0.1 if kind == "ctb" else 0.0)
    return pose_from_rotation(np.array([distance + depth, lateral, z]), Rotation.from_euler("z", 180 + yaw_deg, degrees=True))


class Harness:
    """Mini world + the part of the robot interface the camera feed uses + the chain."""

    def __init__(self, tmp_path, stale_after: float = 1.0, chain: bool = True) -> None:
        p = tmp_path / "objects.yaml"
        p.write_text(YAML)
        self.dictionary = load_dictionary(p)
        self.world = MiniWorld(self.dictionary.marker_sizes(), head_in_odom=HEAD)
        self.clock = ManualClock()
        self.bus = TopicBus()
        self.poses: dict[str, list[ObjectPose]] = {}
        self.upserts, self.removes = [], []
        self.bus.subscribe("object_pose/*", lambda m: self.poses.setdefault(m.object, []).append(m))
        self.bus.subscribe("scene/upsert", self.upserts.append)
        self.bus.subscribe("scene/remove", self.removes.append)
        if chain:
            self.chain = PerceptionChain(self.bus, self, self.clock, self.dictionary, {"stale_after": stale_after})

    # the robot interface's camera part, for the camera feed
    def camera_names(self) -> tuple[str, ...]:
        return ("head_left", "head_right")

    def capture(self, camera: str):
        return self.world.capture(camera, self.clock.now())

    def place(self, name: str, pose: Pose, displace: np.ndarray | None = None) -> None:
        for m in self.dictionary.objects[name].markers:
            marker = compose(pose, inverse(m.object_in_marker))
            if displace is not None:
                marker = Pose(marker.position + displace, marker.quaternion)
            self.world.set_marker(m.id, marker)

    def hide(self, name: str) -> None:
        for m in self.dictionary.objects[name].markers:
            self.world.hide_marker(m.id)

    def run(self, seconds: float, dt: float = 0.05, poll=None) -> None:
        for _ in range(int(round(seconds / dt))):
            (poll or self.chain.poll)()
            self.clock.advance(dt)

    def latest(self, name: str) -> ObjectPose:
        return self.poses[name][-1]


@pytest.fixture
def harness(tmp_path):
    return Harness(tmp_path)


@pytest.mark.parametrize(
    "distance,lateral,yaw", [(0.6, 0.0, 0.0), (0.8, 0.08, 15.0), (1.0, -0.05, -10.0)]
)
def test_filtered_pose_accuracy(harness, distance, lateral, yaw):
    ctb = object_pose(distance, lateral, yaw)
    restraint = object_pose(distance, lateral - 0.3 if lateral <= 0 else lateral - 0.25, -yaw, kind="restraint")
    harness.place("ctb", ctb)
    harness.place("restraint", restraint)
    harness.run(1.0)
    for name, truth in (("ctb", ctb), ("restraint", restraint)):
        got = harness.latest(name)
        err_mm, err_deg = position_error(got.pose, truth) * 1e3, np.degrees(angle_error(got.pose, truth))
        assert err_mm <= 3.0 and err_deg <= 1.0, f"{name} at {distance} m: {err_mm:.2f} mm {err_deg:.2f} deg"


@pytest.mark.parametrize(
    "mode,pose_filter",
    [("one_in_five", TrimmedSlerpFilter()), ("bernoulli", MedianHalfFilter())],
)
def test_twenty_percent_errant_detections(tmp_path, mode, pose_filter):
    """20 % of detections replaced by errant poses (3-15 cm off, ~20 deg turned). The paper's
    filter holds when they are spread evenly (one random detection in each five); with a coin
    flip per detection a window of 20 often holds more than a quarter, which the paper's
    mean-anchored trim cannot survive, so that case uses the median-anchored filter."""
    h = Harness(tmp_path, chain=False)
    rng = np.random.default_rng(7)
    detector = make_detector("aruco", h.dictionary.marker_sizes(), h.dictionary.aruco_dictionary)
    feed = CameraFeed(h, h.bus, h.clock, rate_hz=10.0)
    MarkerDetectorNode(h.bus, detector, ("head_left", "head_right"), output="markers/raw")
    TransformSupervisor(h.bus, h.dictionary, pose_filter=pose_filter)
    replaced = [0, 0]
    block_pick = [0]

    def corrupt(msg: MarkerDetections) -> None:
        out = []
        for d in msg.detections:
            if replaced[1] % 5 == 0:
                block_pick[0] = int(rng.integers(5))
            errant = rng.random() < 0.2 if mode == "bernoulli" else replaced[1] % 5 == block_pick[0]
            replaced[1] += 1
            if errant:
                replaced[0] += 1
                off = rng.uniform(0.03, 0.15) * rng.choice([-1, 1], 3)
                turn = Rotation.from_rotvec(rng.normal(0, np.radians(20), 3))
                wrong = pose_from_rotation(d.pose.position + off, turn * Rotation.from_quat(np.roll(d.pose.quaternion, -1)))
                d = MarkerDetection(d.id, d.size, wrong, d.cameras, d.reprojection_error_px)
            out.append(d)
        h.bus.publish("markers", MarkerDetections(tuple(out), msg.stamp))

    h.bus.subscribe("markers/raw", corrupt)
    ctb = object_pose(0.8, 0.03, 8.0)
    h.place("ctb", ctb)
    h.hide("restraint")
    h.run(3.0, poll=feed.poll)
    assert 0.12 < replaced[0] / replaced[1] < 0.3 and replaced[1] >= 50
    errors = [position_error(p.pose, ctb) for p in h.poses["ctb"] if p.samples >= 12]
    assert errors and max(errors) <= 0.005, f"max error {max(errors) * 1e3:.2f} mm"


def test_template_appears_follows_and_goes_stale(harness):
    harness.hide("ctb")
    harness.hide("restraint")
    harness.run(0.5)
    assert harness.upserts == []
    ctb = object_pose(0.8)
    harness.place("ctb", ctb)
    t_view = harness.clock.now()
    harness.run(1.0)
    first = next(u for u in harness.upserts if u.object == "ctb")
    assert first.template == "ctb" and first.stamp - t_view <= 1.0
    # the object moves 6 cm to the left and turns 10 deg: the template follows
    moved = object_pose(0.8, 0.06, 10.0)
    harness.place("ctb", moved)
    harness.run(1.5)
    last = [u for u in harness.upserts if u.object == "ctb"][-1]
    assert position_error(last.pose, moved) <= 0.003 and np.degrees(angle_error(last.pose, moved)) <= 1.0
    # hidden: removed after the stale time (1 s), not before
    harness.hide("ctb")
    t_hide = harness.clock.now()
    harness.run(0.8)
    assert harness.removes == []
    harness.run(0.6)
    assert harness.removes == ["ctb"]
    assert harness.clock.now() - t_hide > 1.0


def test_displaced_marker_shifts_the_template(harness):
    """The paper's fault: the restraint's marker 2 cm low. The chain cannot know."""
    restraint = object_pose(0.8, -0.2, 0.0, kind="restraint")
    harness.hide("ctb")
    harness.place("restraint", restraint)
    harness.run(1.0)
    honest = harness.latest("restraint").pose
    harness.place("restraint", restraint, displace=np.array([0.0, 0.0, -0.02]))
    harness.run(1.5)
    shifted = harness.latest("restraint").pose
    shift = np.asarray(shifted.position) - np.asarray(honest.position)
    np.testing.assert_allclose(shift, [0.0, 0.0, -0.02], atol=0.002)


def test_detector_node_stereo_grouping_and_camera_dropout(tmp_path):
    h = Harness(tmp_path, chain=False)
    detector = make_detector("aruco", h.dictionary.marker_sizes(), h.dictionary.aruco_dictionary)
    MarkerDetectorNode(h.bus, detector, ("head_left", "head_right"))
    got: list[MarkerDetections] = []
    h.bus.subscribe("markers", got.append)
    ctb = object_pose(0.7, 0.0, 5.0)
    h.place("ctb", ctb)
    h.hide("restraint")
    h.bus.publish("camera/head_left", h.capture("head_left"))
    assert got == []  # waits for its stereo partner
    h.bus.publish("camera/head_right", h.capture("head_right"))
    assert len(got) == 1 and {d.id for d in got[0].detections} == {7, 8}
    assert all(d.cameras == ("head_left", "head_right") for d in got[0].detections)
    # the right camera drops out: each left frame is processed alone when the next one arrives
    h.clock.advance(0.1)
    h.bus.publish("camera/head_left", h.capture("head_left"))
    h.clock.advance(0.1)
    h.bus.publish("camera/head_left", h.capture("head_left"))
    assert len(got) == 2 and all(d.cameras == ("head_left",) for d in got[1].detections)
    for d in got[1].detections:
        _obj, spec = h.dictionary.marker(d.id)
        assert position_error(compose(d.pose, spec.object_in_marker), ctb) < 0.006
