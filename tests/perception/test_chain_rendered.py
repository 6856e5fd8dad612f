"""The whole chain on frames rendered by the flight world: camera feed -> detector node ->
Transform Supervisor -> AT Supervisor on one TopicBus, the robot on a ManualClock. Truth comes
from the WorldOracle, here in the test only."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.perception.camera_feed import CameraFeed
from flight.perception.chain import PerceptionChain
from flight.perception.detectors import make_detector
from flight.perception.filters import MedianHalfFilter, TrimmedSlerpFilter
from flight.geometry import angle_error, pose_from, position_error, rotation_of
from flight.perception.marker_node import MarkerDetectorNode
from flight.perception.messages import MarkerDetection, MarkerDetections, ObjectPose
from flight.perception.transform_supervisor import TransformSupervisor
from flight.robot.sim.faults import CameraDropoutFault, MarkerDisplaced, MarkerNoise
from flight.topics import TopicBus
from tests.perception.flight_world import FlightWorld


class Recorder:
    """Everything the chain publishes, by topic."""

    def __init__(self, bus: TopicBus) -> None:
        self.poses: dict[str, list[ObjectPose]] = {}
        self.markers: list[MarkerDetections] = []
        self.upserts, self.removes = [], []
        bus.subscribe("object_pose/*", lambda m: self.poses.setdefault(m.object, []).append(m))
        bus.subscribe("markers", self.markers.append)
        bus.subscribe("scene/upsert", self.upserts.append)
        bus.subscribe("scene/remove", self.removes.append)


def run(world: FlightWorld, poll, seconds: float, dt: float = 0.05) -> None:
    for _ in range(int(round(seconds / dt))):
        poll()
        world.robot.advance(dt)


def chain_on(world: FlightWorld, **settings) -> tuple[TopicBus, PerceptionChain, Recorder]:
    bus = TopicBus()
    rec = Recorder(bus)
    return bus, PerceptionChain(bus, world.robot, world.clock, world.dictionary, settings), rec


@pytest.mark.parametrize("distance,lateral,yaw_deg", [(0.6, 0.0, 0.0), (0.8, 0.06, 8.0), (1.0, -0.08, -10.0)])
def test_filtered_pose_accuracy(distance, lateral, yaw_deg):
    w = FlightWorld()
    reached = w.aim(distance, lateral, yaw_deg)
    assert abs(reached - distance) < 0.03
    _bus, chain, rec = chain_on(w)
    run(w, chain.poll, 1.0)
    for name in ("ctb", "restraint"):
        got, truth = rec.poses[name][-1], w.oracle.object_pose(name)
        err_mm, err_deg = position_error(got.pose, truth) * 1e3, math.degrees(angle_error(got.pose, truth))
        assert err_mm <= 3.0 and err_deg <= 1.0, f"{name} at {distance} m: {err_mm:.2f} mm {err_deg:.2f} deg"


@pytest.mark.parametrize(
    "mode,pose_filter", [("one_in_five", TrimmedSlerpFilter()), ("coin_flip", MedianHalfFilter())]
)
def test_twenty_percent_errant_poses(mode, pose_filter):
    """20 % of the detections replaced by errant poses (3-15 cm off, ~20 deg turned) between the
    detector node and the Transform Supervisor. The paper's filter holds when they are spread
    evenly (one random detection in each five); with a coin flip per detection a window of 20
    often holds more than a quarter, which its mean-anchored trim cannot survive, so that case
    plugs in the median-anchored filter."""
    w = FlightWorld()
    w.aim(0.8)
    bus = TopicBus()
    rec = Recorder(bus)
    rng = np.random.default_rng(7)
    detector = make_detector("aruco", w.dictionary.marker_sizes(), w.dictionary.aruco_dictionary)
    feed = CameraFeed(w.robot, bus, w.clock, rate_hz=10.0)
    MarkerDetectorNode(bus, detector, ("head_left", "head_right"), output="markers/raw")
    TransformSupervisor(bus, w.dictionary, pose_filter=pose_filter, window=20, max_age=2.0)
    count = {"all": 0, "errant": 0}
    per_object: dict[str, list[int]] = {}  # object -> [detections so far, errant pick in this five]

    def corrupt(msg: MarkerDetections) -> None:
        out = []
        for d in msg.detections:
            seq = per_object.setdefault(w.dictionary.marker(d.id)[0].name, [0, 0])
            if seq[0] % 5 == 0:
                seq[1] = int(rng.integers(5))
            errant = rng.random() < 0.2 if mode == "coin_flip" else seq[0] % 5 == seq[1]
            seq[0] += 1
            count["all"] += 1
            if errant:
                count["errant"] += 1
                off = rng.uniform(0.03, 0.15) * rng.choice([-1, 1], 3)
                turn = Rotation.from_rotvec(rng.normal(0, math.radians(20), 3))
                d = MarkerDetection(d.id, d.size, pose_from(d.pose.position + off, turn * rotation_of(d.pose)),
                                    d.cameras, d.reprojection_error_px)
            out.append(d)
        bus.publish("markers", MarkerDetections(tuple(out), msg.stamp))

    bus.subscribe("markers/raw", corrupt)
    run(w, feed.poll, 4.0)
    # the corruption's own rate: 20 % of >= 100 detections, within two binomial deviations
    assert count["all"] >= 100 and 0.12 < count["errant"] / count["all"] < 0.28
    for name in ("ctb", "restraint"):
        truth = w.oracle.object_pose(name)
        errors = [position_error(p.pose, truth) for p in rec.poses[name] if p.samples >= 12]
        assert len(errors) > 10 and max(errors) <= 0.005, f"{name}: max error {max(errors) * 1e3:.2f} mm"


def test_world_errant_marker_fault_with_the_default_chain():
    """The world's own fault: rendered markers now and then jump (per camera and frame). The
    stereo consistency gate drops most; the paper's filter trims the rest."""
    w = FlightWorld(faults=(MarkerNoise(std_m=0.0, std_deg=0.0, share=0.25, seed=3),))
    w.aim(0.8)
    _bus, chain, rec = chain_on(w)
    run(w, chain.poll, 3.0)
    assert chain.detector_node.dropped >= 10  # the fault really produced inconsistent views
    truth = w.oracle.object_pose("ctb")
    errors = [position_error(p.pose, truth) for p in rec.poses["ctb"] if p.samples >= 12]
    assert errors and max(errors) <= 0.005


def test_template_appears_follows_and_goes_stale():
    w = FlightWorld()
    w.aim(0.8)
    w.look_away()
    w.robot.advance(1.5)
    bus, chain, rec = chain_on(w, stale_after=1.0)
    seen_at: list[float] = []
    bus.subscribe("camera/head_left", lambda f: seen_at.append(f.stamp) if not seen_at and all(
        w.marker_in_view(f, m) for m in (7, 8)) else None)
    run(w, chain.poll, 0.5)
    assert rec.upserts == [] and seen_at == []
    w.look_back()
    run(w, chain.poll, 2.0)
    assert seen_at, "the markers never came into view"
    first = next(u for u in rec.upserts if u.object == "ctb")
    assert first.template == "ctb" and first.stamp - seen_at[0] <= 1.0
    # the strap let go and the bag moved 3 cm along the shelf (test-side teleports)
    w.oracle.wind_in_strap()
    before = w.oracle.object_pose("ctb")
    adr = w.sim.model.jnt_qposadr[w.sim.world.joint("ctb_free")]
    w.sim.data.qpos[adr + 1] += 0.03
    mujoco.mj_forward(w.sim.model, w.sim.data)
    run(w, chain.poll, 2.0)
    moved = w.oracle.object_pose("ctb")
    assert position_error(moved, before) > 0.02
    last = [u for u in rec.upserts if u.object == "ctb"][-1]
    assert position_error(last.pose, moved) <= 0.003 and math.degrees(angle_error(last.pose, moved)) <= 1.0
    # the head turns away: removed after the stale time (1 s), not before
    w.look_away()
    t_hide = w.clock.now()
    run(w, chain.poll, 0.8)
    assert "ctb" not in rec.removes
    run(w, chain.poll, 1.0)
    assert rec.removes.count("ctb") == 1 and "ctb" not in chain.at_supervisor.placed
    assert w.clock.now() - t_hide > 1.0


def test_displaced_marker_shifts_the_template():
    """The paper's fault: the restraint's marker 2 cm low. The chain cannot know."""
    placements = {}
    for label, faults in (("honest", ()), ("displaced", (MarkerDisplaced(3, offset_m=(0.0, 0.0, -0.02)),))):
        w = FlightWorld(faults=faults)
        w.aim(0.8)
        _bus, chain, rec = chain_on(w)
        run(w, chain.poll, 1.0)
        placements[label] = [u for u in rec.upserts if u.object == "restraint"][-1].pose
        truth = w.oracle.object_pose("restraint")
    shift = np.asarray(placements["displaced"].position) - np.asarray(placements["honest"].position)
    np.testing.assert_allclose(shift, [0.0, 0.0, -0.02], atol=0.002)
    assert position_error(placements["displaced"], truth) > 0.018  # the template is off the true buckle


def test_detector_node_stereo_grouping_and_camera_dropout():
    w = FlightWorld()
    w.aim(0.7)
    bus = TopicBus()
    detector = make_detector("aruco", w.dictionary.marker_sizes(), w.dictionary.aruco_dictionary)
    MarkerDetectorNode(bus, detector, ("head_left", "head_right"))
    got: list[MarkerDetections] = []
    bus.subscribe("markers", got.append)
    bus.publish("camera/head_left", w.robot.capture("head_left"))
    assert got == []  # waits for its stereo partner
    bus.publish("camera/head_right", w.robot.capture("head_right"))
    assert len(got) == 1 and {d.id for d in got[0].detections} == {3, 7, 8}
    assert all(d.cameras == ("head_left", "head_right") for d in got[0].detections)
    # the right camera drops out: each left frame is processed alone when the next one arrives
    for _ in range(2):
        w.robot.advance(0.1)
        bus.publish("camera/head_left", w.robot.capture("head_left"))
    assert len(got) == 2 and all(d.cameras == ("head_left",) for d in got[1].detections)
    for d in got[1].detections:
        assert position_error(d.pose, w.oracle.marker_pose(d.id)) < 0.006


def test_right_camera_dropout_keeps_the_chain_going_on_one_camera():
    w = FlightWorld(faults=(CameraDropoutFault(start_s=0.0, duration_s=1e9, cameras=("head_right",)),))
    w.aim(0.8)
    _bus, chain, rec = chain_on(w)
    run(w, chain.poll, 1.0)
    assert chain.feed.failures >= 9
    assert all(d.cameras == ("head_left",) for m in rec.markers for d in m.detections)
    for name in ("ctb", "restraint"):
        assert position_error(rec.poses[name][-1].pose, w.oracle.object_pose(name)) <= 0.005
