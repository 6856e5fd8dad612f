"""The controller enforces limits; the software e-stop freezes the arms until reset."""

from __future__ import annotations

import numpy as np
import pytest

from flight.robot.interface import JointTrajectory, RobotFault
from flight.robot.sim import model as robot_model
from flight.robot.sim.faults import JointFault
from tests.robot.conftest import make_rig

ARM = robot_model.ARM_JOINTS["right"]


def _swing(robot, duration: float = 2.0) -> JointTrajectory:
    q0 = np.array([robot.joint_state().get(n) for n in ARM])
    q1 = q0 + np.array([0.5, 0.2, 0.3, 0.6, 0.4, 0.3, -0.3])
    return JointTrajectory(ARM, np.array([0.0, duration]), np.vstack([q0, q1]))


def test_joint_fault_trips_the_estop_which_holds_until_reset() -> None:
    rig = make_rig(faults=(JointFault(joint="r_joint3", at_s=0.8),))
    robot = rig.robot
    traj = _swing(robot)
    robot.start_trajectory(traj)
    robot.advance(1.0)
    fs = robot.fault_state()
    assert fs.estop and "joint_fault:r_joint3" in fs.faults
    status = robot.trajectory_status()
    assert not status.active and status.aborted_reason == "estop"
    robot.advance(0.2)
    held = np.array([robot.joint_state().get(n) for n in ARM])
    robot.advance(1.0)
    after = np.array([robot.joint_state().get(n) for n in ARM])
    assert np.max(np.abs(after - held)) < 2e-3  # frozen
    assert np.max(np.abs(after - traj.positions[-1])) > 0.1  # it never got there
    with pytest.raises(RobotFault):
        robot.command_positions(ARM, traj.positions[-1])
    with pytest.raises(RobotFault):
        robot.start_trajectory(traj)
    robot.reset()
    assert not robot.fault_state().estop
    robot.command_positions(ARM, traj.positions[-1])
    robot.advance(1.5)
    now = np.array([robot.joint_state().get(n) for n in ARM])
    assert np.max(np.abs(now - traj.positions[-1])) < 0.01


def test_reset_is_refused_while_the_cause_persists() -> None:
    rig = make_rig(faults=(JointFault(joint="l_joint1", at_s=0.1, persist_for=1.0),))
    rig.robot.advance(0.3)
    assert rig.robot.fault_state().estop
    with pytest.raises(RobotFault, match="still present"):
        rig.robot.reset()
    rig.robot.advance(1.0)
    rig.robot.reset()
    assert rig.robot.fault_state() == type(rig.robot.fault_state())(False, ())


def test_operator_estop_and_stop(rig) -> None:
    rig.robot.start_trajectory(_swing(rig.robot))
    rig.robot.advance(0.5)
    rig.robot.stop()
    assert rig.robot.trajectory_status().aborted_reason == "stopped"
    rig.robot.trigger_estop("operator")
    assert rig.robot.fault_state().faults == ("operator",)


def test_commands_are_clamped_to_joint_limits_and_bad_ones_rejected(rig) -> None:
    spec = robot_model.joint_specs()["r_joint3"]
    rig.robot.command_positions(("r_joint3",), np.array([spec.upper + 1.0]))
    rig.robot.advance(1.5)
    assert rig.robot.joint_state().get("r_joint3") <= spec.upper + 0.01
    with pytest.raises(ValueError, match="unknown joint"):
        rig.robot.command_positions(("r_elbow",), np.array([0.0]))
    with pytest.raises(ValueError, match="presets"):
        rig.robot.command_positions(("r_index_0",), np.array([0.0]))
    with pytest.raises(ValueError):
        rig.robot.command_positions(ARM, np.zeros(3))
    with pytest.raises(ValueError, match="strictly increase"):
        rig.robot.start_trajectory(JointTrajectory(ARM, np.array([0.0, 0.0]), np.zeros((2, 7))))
    with pytest.raises(ValueError, match="effort"):
        rig.robot.set_hand("right", "power", 1.5)
    with pytest.raises(ValueError):
        rig.robot.advance(-1.0)


def test_torque_limits_hold_under_load(rig) -> None:
    """A blocked joint never gets more than its torque limit from its servo."""
    rig.robot.command_positions(("r_joint1",), np.array([-1.6]))
    for _ in range(20):
        rig.robot.advance(0.05)
        effort = rig.robot.joint_state().effort[rig.robot.joint_names().index("r_joint1")]
        assert abs(effort) <= robot_model.joint_specs()["r_joint1"].force + 1e-6
