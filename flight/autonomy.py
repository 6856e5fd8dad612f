"""The flight side's autonomy, wired: perception, planning scene, planner, TaskForce engine
(:mod:`flight.runner`), the downlink, the e-stop protocol, the operator's actions, the command
catalogue and the recording. It builds and connects them; each does its own job.

One loop drives it (``flight.__main__``): ``app.poll()`` delivers commands and operator actions,
:meth:`Autonomy.tick` runs one engine tick, lets ``tick_dt`` of robot time pass while a Task is
running, feeds the perception chain and sends the compact reports down."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.app import FlightApp
from flight.commands import BUILTIN_MISSION, builtin_missions, register_commands
from flight.compute import ComputeMeter
from flight.downlink import Downlink
from flight.estop import EStop
from flight.mission_time import MissionTime
from flight.operator_actions import OperatorActions
from flight.perception.chain import PerceptionChain
from flight.perception.dictionary import load_dictionary
from flight.perception_recording import record_perception
from flight.planning.kinematics import Kinematics
from flight.planning.motion import MotionPlanner
from flight.planning.world import PlanningWorld, load_map
from flight.procedures import ProcedureLibrary
from flight.recording import FlightRecorder
from flight.robot.hands import preset_targets
from flight.robot.interface import HandPreset, RobotInterface
from flight.robot.joints import HAND_JOINTS
from flight.robot.sim.model import robot_mjcf
from flight.runner import Runner
from flight.slots import load_slots
from flight.stations import load_stations
from flight.task_library.services import Services
from flight.taskforce import Engine
from flight.teleop_steps import load_teleop_steps
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["Autonomy", "PERCEPTION"]

OBJECTS_FILE = Path(__file__).resolve().parents[1] / "ops" / "objects.yaml"
# The chain runs all through the mission: templates follow what moves (the released strap, the
# bag), and a template whose markers are gone for stale_after (the strap swung away) leaves the scene.
PERCEPTION = {"rate_hz": 2.5, "window": 8, "max_age": 2.5, "min_samples": 3, "stale_after": 3.0}


class Autonomy:
    """Everything the flight process does on its own between two operator commands."""

    def __init__(self, app: FlightApp, robot: RobotInterface, clock: Clock, run_dir: Path, run_id: str,
                 *, planner_wrapper: Any = None, on_mission_start: Any = None, tick_dt: float = 0.05,
                 warp: float | None = None, compute_scale: float = 1.0) -> None:
        self.app, self.robot, self.clock, self.run_dir = app, robot, clock, Path(run_dir)
        self.bus = TopicBus()
        self.dictionary = load_dictionary(OBJECTS_FILE)
        self.compute = ComputeMeter(compute_scale)
        perception = PerceptionChain(self.bus, robot, clock, self.dictionary, PERCEPTION, work=self.compute.measure)
        scene = PlanningScene(TemplateLibrary(), self.bus)
        xml = robot_mjcf()
        planner: Any = MotionPlanner(PlanningWorld(xml, load_map(), scene), Kinematics(xml),
                                     hand_pose=_hand_pose)
        if planner_wrapper is not None:
            planner = planner_wrapper(planner)
        self.recorder = FlightRecorder(self.run_dir, run_id, mujoco.MjModel.from_xml_string(xml))
        self.services = Services(robot, clock, self.bus, scene, planner, perception, load_stations(),
                                 slots=load_slots(), tick_dt=tick_dt, recorder=self.recorder)
        record_perception(self.bus, self.recorder, scene, clock)
        self.time = MissionTime(clock, app.store, self.compute, warp)
        self.downlink = Downlink(app, clock, robot, self.recorder, scene, self.dictionary, self.services.counters,
                                 self.time)
        self.estop = EStop(robot, clock, app.send_down, self.downlink.ask)
        self.procedures = ProcedureLibrary(app.store, builtin_missions())
        self.runner = Runner(app, robot, clock, self.run_dir, self.services, self.procedures, self.downlink,
                             self.estop, self.time, self.compute, self.recorder, load_teleop_steps(),
                             on_mission_start)
        self.actions = OperatorActions(lambda: self.runner.engine, self.estop, scene, self.dictionary,
                                       self.recorder, clock)
        register_commands(app, self.runner, self.downlink, robot, self.services.slots, clock)
        app.on_action = self.actions.answer
        self.runner.restore(BUILTIN_MISSION)

    @property
    def engine(self) -> Engine | None:
        """The running (or last) block's engine."""
        return self.runner.engine

    def busy(self) -> bool:
        return self.runner.busy()

    def tick(self) -> bool:
        """One engine tick and ``tick_dt`` of robot time if anything runs; False when idle."""
        return self.runner.tick()

    def close(self) -> None:
        self.runner.close()
        self.recorder.close()


def _hand_pose(side: str, preset: HandPreset) -> dict[str, float]:
    """The hand's joint angles for a preset: the planner checks each segment with the hand
    shaped as the waypoint commands (the robot's own hand table, not the world)."""
    return preset_targets(preset, HAND_JOINTS[side])
