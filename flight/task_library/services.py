"""What the robot's library Tasks need, handed to the TaskForce engine as one opaque object.

TaskForce knows nothing of robots; the flight wiring (``flight.autonomy``) builds this and
gives it to the engine, and robot Tasks reach it as ``self.services``. What the steps learn
(poses planned with, references) is not here: the engine owns it (:mod:`flight.task_library.memory`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from flight.affordance.scene import PlanningScene
from flight.control.checks import WristTare
from flight.perception.chain import PerceptionChain
from flight.planning.motion import MotionPlanner
from flight.robot.interface import Pose, RobotInterface
from flight.topics import TopicBus
from shared.clock import Clock

__all__ = ["Services"]


@dataclass
class Services:
    robot: RobotInterface
    clock: Clock
    bus: TopicBus
    scene: PlanningScene
    planner: MotionPlanner
    perception: PerceptionChain
    stations: dict[str, dict[str, float]]  # named joint postures (ops/map.yaml `stations`)
    slots: dict[str, Pose] = field(default_factory=dict)  # the rack's slot frames (ops/map.yaml `slots`)
    tick_dt: float = 0.05  # s of mission time a robot Task lets pass per engine tick
    recorder: Any = None  # flight.recording.FlightRecorder, or None
    counters: dict[str, int] = field(default_factory=dict)  # e.g. help requests saved by recovery
    tares: dict[str, WristTare] = field(default_factory=dict)  # per hand: its wrist read free, before a grasp

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + n
