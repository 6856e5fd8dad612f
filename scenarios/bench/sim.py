"""``scenarios bench sim``: how fast the flight world runs on this machine.

* ``realtime_factor``: simulated seconds per wall second of the full scene (robot, rack, bag,
  strap) stepped headless through the robot interface (servo loop included, ManualClock), while
  the right arm follows a trajectory (so the controller does real work), and at rest.
* ``render_fps``: head-camera frames per second at 640x480 through ``MujocoRobot.capture``
  (shadows off, no multisampling), from the rack_front station.
"""

from __future__ import annotations

import time

import numpy as np

from flight.robot.interface import JointTrajectory
from flight.robot.sim import model as robot_model
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from shared.clock import ManualClock

SIM_SECONDS = 10.0
FRAMES = 60


def _robot() -> MujocoRobot:
    return MujocoRobot(Simulation(), ManualClock())


def _realtime(robot: MujocoRobot, moving: bool) -> float:
    if moving:
        arm = robot_model.ARM_JOINTS["right"]
        q0 = np.array([robot.joint_state().get(n) for n in arm])
        q1 = q0 + np.array([0.4, 0.2, 0.3, 0.5, 0.3, 0.2, -0.2])
        times = np.array([0.0, SIM_SECONDS / 2, SIM_SECONDS])
        robot.start_trajectory(JointTrajectory(arm, times, np.vstack([q0, q1, q0])))
    t0 = time.perf_counter()
    for _ in range(int(SIM_SECONDS / 0.1)):
        robot.advance(0.1)
    return SIM_SECONDS / (time.perf_counter() - t0)


def _render_fps(robot: MujocoRobot) -> float:
    from flight.stations import load_stations

    targets = load_stations()["rack_front"]
    robot.command_positions(tuple(targets), np.array(list(targets.values())))
    robot.advance(20.0)  # the carriage drives 1.4 m at its 0.1 m/s
    robot.capture("head_left")  # the first frame builds the GL context
    t0 = time.perf_counter()
    for i in range(FRAMES):
        robot.capture(robot_model.CAMERAS[i % 2])
    return FRAMES / (time.perf_counter() - t0)


def run(quiet: bool) -> dict:
    robot = _robot()
    moving = _realtime(robot, moving=True)
    resting = _realtime(robot, moving=False)
    fps = _render_fps(robot)
    figures = {
        "realtime_factor": round(min(moving, resting), 1),
        "realtime_factor_moving": round(moving, 1),
        "realtime_factor_resting": round(resting, 1),
        "render_fps": round(fps, 1),
        "sim_seconds": SIM_SECONDS,
        "frames": FRAMES,
    }
    if not quiet:
        print("flight world (robot + rack + CTB + strap), headless, this machine")
        print(f"  real-time factor, arm moving   {moving:8.1f} x   (target >= 20)")
        print(f"  real-time factor, at rest      {resting:8.1f} x")
        print(f"  head camera 640x480            {fps:8.1f} fps (target >= 30)")
    return figures
