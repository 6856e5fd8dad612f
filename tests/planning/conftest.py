"""Shared planning fixtures: the real robot model and map, planner at the rack station."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flight.geometry import pose_from_rpy_deg
from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.planning.kinematics import Kinematics
from flight.planning.motion import MotionPlanner
from flight.planning.world import PlanningWorld, load_map
from flight.robot.interface import JointState
from flight.robot.sim import model as robot_model
from flight.robot.sim.restraint import housing_pose
from flight.robot.sim.world import BAG_HALF, BAG_POSE
from tests.planning.flight_world import OPS, hand_pose, station_joints

# Nominal object poses in odom, from the world's build constants (what perception would place).
CTB_POSE = pose_from_rpy_deg(BAG_POSE[0], [0, 0, 180])
RESTRAINT_POSE = pose_from_rpy_deg(housing_pose(BAG_POSE, BAG_HALF)[0], [0, 0, 180])


def place(scene: PlanningScene, obj: str, template: str, pose) -> None:
    scene.on_upsert(SimpleNamespace(object=obj, template=template, pose=pose, stamp=0.0))


class Planning:
    def __init__(self) -> None:
        xml = robot_model.robot_mjcf()
        self.kin = Kinematics(xml)
        self.scene = PlanningScene(TemplateLibrary())
        self.world = PlanningWorld(xml, load_map(OPS / "map.yaml"), self.scene)
        self.planner = MotionPlanner(self.world, self.kin, hand_pose=hand_pose)
        place(self.scene, "ctb", "ctb", CTB_POSE)
        place(self.scene, "restraint", "restraint_buckle", RESTRAINT_POSE)

    def state(self, **overrides: float) -> JointState:
        joints = dict(robot_model.HOME_POSTURE)
        joints.update(station_joints())
        joints.update(overrides)
        names = self.kin.joint_names
        q = np.array([joints[n] for n in names])
        return JointState(names, q, np.zeros_like(q), np.zeros_like(q), 0.0)


@pytest.fixture(scope="module")
def planning() -> Planning:
    return Planning()
