"""Fixtures for the robot/world tests: a fresh world, robot and oracle on a ManualClock."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.world import build_world
from shared.clock import ManualClock


@dataclass
class Rig:
    sim: Simulation
    robot: MujocoRobot
    oracle: WorldOracle
    clock: ManualClock


def make_rig(faults: tuple = ()) -> Rig:
    sim = Simulation(build_world(faults=faults))
    clock = ManualClock()
    robot = MujocoRobot(sim, clock)
    return Rig(sim, robot, WorldOracle(sim, robot), clock)


@pytest.fixture
def rig() -> Rig:
    r = make_rig()
    yield r
    r.sim.close()
