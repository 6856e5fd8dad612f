"""Transform Supervisor and AT Supervisor on synthetic marker poses, through the TopicBus only."""

import textwrap

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.perception.at_supervisor import ATSupervisor
from flight.perception.dictionary import load_dictionary
from flight.geometry import angle_error, compose, inverse, pose_from, position_error
from flight.perception.messages import MarkerDetection, MarkerDetections, ObjectPose
from flight.perception.transform_supervisor import TransformSupervisor
from flight.robot.interface import Pose
from flight.topics import TopicBus
from shared.clock import ManualClock

YAML = """
aruco_dictionary: DICT_4X4_50
objects:
  ctb:
    template: ctb
    markers:
      - {id: 7, size: 0.05, object_in_marker: {position: [0.0, -0.05, -0.125], rpy_deg: [-90, -90, 0]}}
      - {id: 8, size: 0.05, object_in_marker: {position: [0.15, -0.05, -0.125], rpy_deg: [-90, -90, 0]}}
  restraint:
    template: restraint_buckle
    markers:
      - {id: 3, size: 0.04, object_in_marker: {position: [0, 0, -0.01], rpy_deg: [0, 0, 0]}}
"""


@pytest.fixture
def dictionary(tmp_path):
    p = tmp_path / "objects.yaml"
    p.write_text(textwrap.dedent(YAML))
    return load_dictionary(p)


def marker_pose_for(dictionary, marker_id, obj_in_odom):
    _obj, spec = dictionary.marker(marker_id)
    return compose(obj_in_odom, inverse(spec.object_in_marker))


def detections(dictionary, stamp, obj_in_odom, ids=(7, 8), noise=0.0, rng=None):
    out = []
    for mid in ids:
        pose = marker_pose_for(dictionary, mid, obj_in_odom)
        if noise:
            pose = Pose(pose.position + rng.normal(0, noise, 3), pose.quaternion)
        out.append(MarkerDetection(mid, 0.05, pose, ("head_left",), 0.1))
    return MarkerDetections(tuple(out), stamp)


CTB = pose_from(np.array([0.9, 0.05, 1.1]), Rotation.from_euler("z", 170, degrees=True))


def test_static_transform_and_window(dictionary):
    bus = TopicBus()
    TransformSupervisor(bus, dictionary, window=10, max_age=1.0, min_samples=3)
    got: list[ObjectPose] = []
    bus.subscribe("object_pose/ctb", got.append)
    restraint: list[ObjectPose] = []
    bus.subscribe("object_pose/restraint", restraint.append)
    rng = np.random.default_rng(1)
    bus.publish("markers", detections(dictionary, 0.0, CTB, ids=(7,), noise=0.0005, rng=rng))
    assert got == []  # one sample < min_samples
    bus.publish("markers", detections(dictionary, 0.1, CTB, noise=0.0005, rng=rng))  # 3 samples now
    assert len(got) == 1 and got[-1].samples == 3 and got[-1].stamp == 0.1
    for i in range(2, 12):
        bus.publish("markers", detections(dictionary, 0.1 * i, CTB, noise=0.0005, rng=rng))
    assert got[-1].samples == 10  # window length
    assert position_error(got[-1].pose, CTB) < 0.001 and angle_error(got[-1].pose, CTB) < 1e-9
    assert restraint == []  # no marker of it seen
    # an unknown marker id changes nothing
    n = len(got)
    bus.publish("markers", MarkerDetections((MarkerDetection(42, 0.05, CTB, ("head_left",), 0.1),), 5.0))
    assert len(got) == n


def test_window_ages_out_so_the_pose_follows_a_move(dictionary):
    bus = TopicBus()
    TransformSupervisor(bus, dictionary, window=20, max_age=0.5, min_samples=2)
    got: list[ObjectPose] = []
    bus.subscribe("object_pose/ctb", got.append)
    moved = Pose(CTB.position + np.array([0.0, 0.1, 0.0]), CTB.quaternion)
    t = 0.0
    for _ in range(10):
        bus.publish("markers", detections(dictionary, t, CTB))
        t += 0.1
    for _ in range(7):
        bus.publish("markers", detections(dictionary, t, moved))
        t += 0.1
    assert position_error(got[-1].pose, moved) < 1e-9


def test_at_supervisor_places_updates_and_removes_stale(dictionary):
    bus, clock = TopicBus(), ManualClock()
    at = ATSupervisor(bus, dictionary, clock, stale_after=1.0)
    upserts, removes = [], []
    bus.subscribe("scene/upsert", upserts.append)
    bus.subscribe("scene/remove", removes.append)
    bus.publish("object_pose/ctb", ObjectPose("ctb", CTB, 0.0, 5))
    assert [(u.object, u.template) for u in upserts] == [("ctb", "ctb")]
    bus.publish("object_pose/ctb", ObjectPose("ctb", CTB, 0.1, 5))  # unchanged: no new upsert
    assert len(upserts) == 1
    moved = Pose(CTB.position + np.array([0.01, 0, 0]), CTB.quaternion)
    bus.publish("object_pose/ctb", ObjectPose("ctb", moved, 0.2, 5))
    assert len(upserts) == 2 and position_error(upserts[-1].pose, moved) == 0.0
    bus.publish("object_pose/mystery", ObjectPose("mystery", CTB, 0.2, 5))  # not in the dictionary
    assert len(upserts) == 2
    clock.advance(1.1)
    assert at.poll() == [] and removes == []  # 1.1 - 0.2 = 0.9 s old: fresh
    clock.advance(0.2)
    assert at.poll() == ["ctb"] and removes == ["ctb"] and at.placed == {}
    clock.advance(5.0)
    assert at.poll() == [] and removes == ["ctb"]  # removed once


def test_supervisors_refuse_bad_settings(dictionary):
    with pytest.raises(ValueError):
        TransformSupervisor(TopicBus(), dictionary, window=3, min_samples=5)
    with pytest.raises(ValueError):
        ATSupervisor(TopicBus(), dictionary, ManualClock(), stale_after=0)
