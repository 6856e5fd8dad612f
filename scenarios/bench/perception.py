"""Perception benchmark: detection + pose estimation speed, and delay to a filtered pose.

* ``fps``: frames per second through the marker detector node (ArUco detection, pattern
  refinement, IPPE, stereo pose of every marker) on 640x480 head-camera frames of the flight
  world, OpenCV limited to one thread; rendering is not counted. A stereo pair counts as two
  frames. ``fps_mono`` is the same with one camera and no stereo.
* ``time_to_pose_s``: simulated time from the first frame in which a marker is fully in view
  (truth from the WorldOracle) to the first filtered pose of its object, worst case over
  trials with the head turning to the rack from looking away, both objects.
* ``pose_error_mm`` / ``pose_error_deg``: filtered pose error after 1 s at 0.6, 0.8, 1.0 m.

:class:`FlightWorld` (robot, clock, oracle, aiming the head) is shared with the tests.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

import cv2
import mujoco
import numpy as np

from flight.perception.chain import PerceptionChain
from flight.perception.detectors import make_detector
from flight.perception.dictionary import ObjectDictionary, load_dictionary
from flight.geometry import angle_error, compose, position_error, rotation_of
from flight.perception.marker_node import MarkerDetectorNode
from flight.robot.interface import CameraFrame, Pose
from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.world import build_world
from flight.topics import TopicBus
from shared.clock import ManualClock

OBJECTS_YAML = Path(__file__).resolve().parents[2] / "ops" / "objects.yaml"
LOOK_AT = np.array([2.05, -0.02, 1.25])  # odom: between the bag's markers and the buckle's


class FlightWorld:
    """MujocoRobot on a ManualClock with its WorldOracle (truth for measuring, never for the chain)."""

    def __init__(self, faults: tuple = ()) -> None:
        self.dictionary: ObjectDictionary = load_dictionary(OBJECTS_YAML)
        self.sim = Simulation(build_world(OBJECTS_YAML, faults=faults))
        self.clock = ManualClock()
        self.robot = MujocoRobot(self.sim, self.clock)
        self.oracle = WorldOracle(self.sim, self.robot)

    @staticmethod
    def camera_in_odom(frame: CameraFrame) -> Pose:
        return compose(frame.base_in_odom, frame.pose_in_base)

    def aim(self, distance: float, lateral: float = 0.0, yaw_deg: float = 0.0, settle: float = 1.5) -> float:
        """Drive carriage and neck so the left camera looks at LOOK_AT from ``distance`` m;
        returns the distance reached (from the true camera pose: a scripted set-up)."""
        q = {"carriage_x": 0.0, "carriage_y": lateral, "carriage_yaw": math.radians(yaw_deg), "neck_0": 0.0, "neck_2": 0.0}
        for _ in range(3):  # fixed-point rounds on the true camera pose
            self.go(q, settle)
            cam = self.camera_in_odom(self.robot.capture("head_left"))
            to = LOOK_AT - cam.position
            want = math.atan2(-to[2], math.hypot(to[0], to[1]))  # downward pitch of the view
            have = -math.asin(float(np.clip(rotation_of(cam).apply([0, 0, 1])[2], -1, 1)))
            q["neck_0"] -= (want - have) / 2
            q["neck_2"] -= (want - have) / 2
            q["carriage_x"] += float(np.linalg.norm(to)) - distance
        self.go(q, settle)
        return float(np.linalg.norm(LOOK_AT - self.camera_in_odom(self.robot.capture("head_left")).position))

    def go(self, q: dict[str, float], settle: float) -> None:
        """Put the joints at ``q`` at once (a scripted set-up: the chain, not the robot's motion,
        is measured), held there by the controller, then let ``settle`` s pass."""
        m, d = self.sim.model, self.sim.data
        ctl = self.robot._ctl  # the harness's set-up reaches past the robot interface
        for name, value in q.items():
            d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
            d.qvel[m.jnt_dofadr[m.joint(name).id]] = 0.0
            i = ctl.index[name]
            ctl.goal[i] = ctl.setpoint[i] = value
            ctl._rate[i] = 0.0
        mujoco.mj_forward(m, d)
        self.robot.advance(settle)

    def look_away(self) -> None:
        self.go({"neck_1": math.radians(70)}, 0.0)

    def look_back(self) -> None:
        self.go({"neck_1": 0.0}, 0.0)

    def marker_in_view(self, frame: CameraFrame, marker_id: int, margin_px: float = 2.0) -> bool:
        """Truth: are all four corners of the marker inside the image, in front of the camera?"""
        size = self.dictionary.marker(marker_id)[1].size
        cam, marker = self.camera_in_odom(frame), self.oracle.marker_pose(marker_id)
        h = size / 2
        corners = rotation_of(marker).apply([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]]) + marker.position
        pts = rotation_of(cam).inv().apply(corners - cam.position)
        if np.any(pts[:, 2] <= 0):
            return False
        k = frame.intrinsics
        u = k.fx * pts[:, 0] / pts[:, 2] + k.cx
        v = k.fy * pts[:, 1] / pts[:, 2] + k.cy
        return bool(np.all((u > margin_px) & (u < k.width - margin_px) & (v > margin_px) & (v < k.height - margin_px)))


def _run(world: FlightWorld, poll, seconds: float, dt: float = 0.05) -> None:
    for _ in range(int(round(seconds / dt))):
        poll()
        world.robot.advance(dt)


def _fps(seconds: float) -> tuple[float, float]:
    w = FlightWorld()
    w.aim(0.8)
    pairs = []
    for _ in range(10):
        pairs.append([w.robot.capture("head_left"), w.robot.capture("head_right")])
        w.robot.advance(0.05)
    detector = make_detector("aruco", w.dictionary.marker_sizes(), w.dictionary.aruco_dictionary)
    out = []
    for stereo in (True, False):
        node = MarkerDetectorNode(TopicBus(), detector, ("head_left", "head_right"), stereo=stereo)
        frames, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            for pair in pairs:
                node.process(pair if stereo else pair[:1])
                frames += len(pair) if stereo else 1
        out.append(frames / (time.perf_counter() - t0))
    return out[0], out[1]


def _time_to_pose(trials: int) -> list[float]:
    delays = []
    for trial in range(trials):
        w = FlightWorld()
        w.aim(0.6 + 0.4 * trial / max(1, trials - 1))
        w.look_away()
        w.robot.advance(3.0)  # the neck turns 70 deg at its 30 deg/s
        bus = TopicBus()
        chain = PerceptionChain(bus, w.robot, w.clock, w.dictionary)
        in_view: dict[str, float] = {}
        first_pose: dict[str, float] = {}

        def on_frame(frame: CameraFrame) -> None:
            for name, obj in w.dictionary.objects.items():
                if name not in in_view and any(w.marker_in_view(frame, m.id) for m in obj.markers):
                    in_view[name] = frame.stamp

        bus.subscribe("camera/head_left", on_frame)
        bus.subscribe("object_pose/*", lambda m: first_pose.setdefault(m.object, w.clock.now()))
        _run(w, chain.poll, 0.3 + 0.01 * trial)  # a different camera phase each trial
        w.look_back()
        _run(w, chain.poll, 4.0)
        for name in w.dictionary.objects:
            if name not in in_view or name not in first_pose:
                raise RuntimeError(f"trial {trial}: {name} never {'seen' if name not in in_view else 'posed'}")
            delays.append(first_pose[name] - in_view[name])
    return delays


def _accuracy() -> dict[str, dict[str, float]]:
    mm, deg = {}, {}
    for distance in (0.6, 0.8, 1.0):
        w = FlightWorld()
        w.aim(distance)
        bus = TopicBus()
        last = {}
        bus.subscribe("object_pose/*", lambda m: last.__setitem__(m.object, m))
        chain = PerceptionChain(bus, w.robot, w.clock, w.dictionary)
        _run(w, chain.poll, 1.0)
        for name, pose in last.items():
            truth = w.oracle.object_pose(name)
            key = f"{name}@{distance}m"
            mm[key] = round(position_error(pose.pose, truth) * 1e3, 3)
            deg[key] = round(math.degrees(angle_error(pose.pose, truth)), 3)
    return {"mm": mm, "deg": deg}


def run(quiet: bool) -> dict:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        fps, fps_mono = _fps(3.0)
    finally:
        cv2.setNumThreads(threads)
    delays = _time_to_pose(5)
    acc = _accuracy()
    figures = {
        "fps": round(fps, 1),
        "fps_mono": round(fps_mono, 1),
        "time_to_pose_s": round(max(delays), 3),
        "time_to_pose_median_s": round(statistics.median(delays), 3),
        "pose_error_mm": acc["mm"],
        "pose_error_deg": acc["deg"],
    }
    if not quiet:
        print("perception benchmark (flight world, 640x480, OpenCV on 1 thread)")
        print(f"  detection + pose, stereo   {figures['fps']:8.1f} frames/s   (target >= 30)")
        print(f"  detection + pose, mono     {figures['fps_mono']:8.1f} frames/s")
        print(f"  markers in view -> pose    {figures['time_to_pose_s']:8.3f} s worst, "
              f"{figures['time_to_pose_median_s']:.3f} s median of {len(delays)}   (target <= 0.5)")
        for key in acc["mm"]:
            print(f"  filtered pose error {key:16s} {acc['mm'][key]:6.2f} mm {acc['deg'][key]:5.2f} deg")
    return figures
