"""The flight world for planning tests: the simulated robot at the rack on a ManualClock, the
planner built from the robot model and the map only, and the oracle (test side) standing in
for perception by placing templates at the true object poses."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.control.executor import Execution, ExecutorConfig, run
from flight.control.outcome import Outcome
from flight.planning.kinematics import Kinematics
from flight.planning.motion import MotionPlanner, Plan, PlannerConfig
from flight.planning.trajectory import JointLimits, time_parameterize
from flight.planning.world import PlanningWorld, load_map
from flight.robot.description import command_speeds
from flight.robot.sim import model as robot_model
from flight.robot.hands import preset_targets
from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.world import build_world
from flight.robot.sim.world_spec import WorldSpec
from shared.clock import ManualClock

OPS = Path(__file__).resolve().parents[2] / "ops"
TEMPLATE_OF = {"ctb": "ctb", "restraint": "restraint_buckle"}


def station_joints(name: str = "rack_front") -> dict[str, float]:
    doc = yaml.safe_load((OPS / "map.yaml").read_text())["stations"][name]
    joints = dict(doc["joints"])
    for posture in (doc.get("arms") or {}).values():
        joints.update(posture)
    return joints


class PlanningWorldFixture:
    def __init__(self, planner_config: PlannerConfig = PlannerConfig(), library: TemplateLibrary | None = None,
                 spec: WorldSpec | None = None) -> None:
        self.sim = Simulation(build_world(OPS / "objects.yaml", OPS / "map.yaml", spec=spec))
        self.clock = ManualClock()
        self.robot = MujocoRobot(self.sim, self.clock)
        self.oracle = WorldOracle(self.sim, self.robot)
        xml = robot_model.robot_mjcf()
        self.kin = Kinematics(xml)
        self.scene = PlanningScene(library or TemplateLibrary())
        self.world = PlanningWorld(xml, load_map(OPS / "map.yaml"), self.scene)
        self.planner = MotionPlanner(self.world, self.kin, planner_config, hand_pose)

    def go_to_station(self, name: str = "rack_front") -> None:
        target = station_joints(name)
        names = tuple(target)
        state = self.robot.joint_state()
        q0 = np.array([state.get(n) for n in names])
        limits = JointLimits(np.array(command_speeds(names)), np.full(len(names), 1.0))
        traj = time_parameterize(names, np.array([q0, [target[n] for n in names]]), limits)
        self.robot.start_trajectory(traj)
        t = 0.0
        while self.robot.trajectory_status().active and t < float(traj.times[-1]) + 5:
            self.robot.advance(0.1)
            t += 0.1
        self.robot.advance(0.5)

    def place_from_truth(self, *objects: str) -> None:
        """Test-only stand-in for perception: a TemplatePlacement at the true pose."""
        for obj in objects:
            pose = self.oracle.template_pose(obj)
            self.scene.on_upsert(SimpleNamespace(object=obj, template=TEMPLATE_OF[obj], pose=pose, stamp=self.clock.now()))

    def plan(self, obj: str, waypoint_set: str, **kw: int) -> Plan:
        return self.planner.plan_set(obj, waypoint_set, self.robot.joint_state(), stamp=self.clock.now(), **kw)

    def execute(self, plan: Plan, config: ExecutorConfig = ExecutorConfig()) -> tuple[Outcome, Execution]:
        execution = Execution(self.robot, self.kin, plan, self.clock, config)
        return run(execution, step_s=0.02), execution


def hand_pose(side, preset) -> dict[str, float]:
    """The robot's preset table (part of the robot description, like its MJCF)."""
    return preset_targets(preset, robot_model.HAND_JOINTS[side])
