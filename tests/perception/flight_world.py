"""The flight world for perception tests: MujocoRobot on a ManualClock, the WorldOracle for
truth (test side only), the head aimed at the rack from a chosen distance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flight.perception.dictionary import ObjectDictionary, load_dictionary
from flight.perception.geometry import compose, rotation_of
from flight.robot.interface import CameraFrame, Pose
from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.world import build_world
from shared.clock import ManualClock

OBJECTS_YAML = Path(__file__).resolve().parents[2] / "ops" / "objects.yaml"
# where the head looks: between the bag's markers and the buckle's (odom)
LOOK_AT = np.array([2.05, -0.02, 1.25])


class FlightWorld:
    def __init__(self, faults: tuple = ()) -> None:
        self.dictionary: ObjectDictionary = load_dictionary(OBJECTS_YAML)
        self.sim = Simulation(build_world(OBJECTS_YAML, faults=faults))
        self.clock = ManualClock()
        self.robot = MujocoRobot(self.sim, self.clock)
        self.oracle = WorldOracle(self.sim, self.robot)

    def camera_in_odom(self, frame: CameraFrame) -> Pose:
        return compose(frame.base_in_odom, frame.pose_in_base)

    def aim(self, distance: float, lateral: float = 0.0, yaw_deg: float = 0.0, settle: float = 1.5) -> float:
        """Drive carriage and neck so the left camera sees LOOK_AT from ``distance`` m;
        returns the camera-to-target distance reached (truth, for the test's own checks)."""
        q = {"carriage_x": 0.0, "carriage_y": lateral, "carriage_yaw": math.radians(yaw_deg), "neck_0": 0.0, "neck_2": 0.0}
        for _ in range(3):  # a few fixed-point rounds on the true camera pose
            self.robot.command_positions(tuple(q), np.array(list(q.values())))
            self.robot.advance(settle)
            cam = self.camera_in_odom(self.robot.capture("head_left"))
            to = LOOK_AT - cam.position
            pitch = math.atan2(-to[2], math.hypot(to[0], to[1]))  # down is positive here
            current = -math.asin(float(np.clip(rotation_of(cam).apply([0, 0, 1])[2], -1, 1)))
            q["neck_0"] -= (pitch - current) / 2
            q["neck_2"] -= (pitch - current) / 2
            q["carriage_x"] += float(np.linalg.norm(to)) - distance
        self.robot.command_positions(tuple(q), np.array(list(q.values())))
        self.robot.advance(settle)
        return float(np.linalg.norm(LOOK_AT - self.camera_in_odom(self.robot.capture("head_left")).position))

    def look_away(self) -> None:
        self.robot.command_positions(("neck_1",), np.array([math.radians(70)]))

    def look_back(self) -> None:
        self.robot.command_positions(("neck_1",), np.array([0.0]))

    def marker_in_view(self, frame: CameraFrame, marker_id: int, margin_px: float = 2.0) -> bool:
        """Truth: are all four corners of the marker inside the image (and in front)?"""
        spec = self.dictionary.marker(marker_id)[1]
        cam = self.camera_in_odom(frame)
        marker = self.oracle.marker_pose(marker_id)
        h = spec.size / 2
        corners = rotation_of(marker).apply([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]]) + marker.position
        pts = rotation_of(cam).inv().apply(corners - cam.position)
        if np.any(pts[:, 2] <= 0):
            return False
        k = frame.intrinsics
        u = k.fx * pts[:, 0] / pts[:, 2] + k.cx
        v = k.fy * pts[:, 1] / pts[:, 2] + k.cy
        return bool(np.all((u > margin_px) & (u < k.width - margin_px) & (v > margin_px) & (v < k.height - margin_px)))
