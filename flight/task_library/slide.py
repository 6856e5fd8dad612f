"""The carriage's vertical slide moved alone, the arms held: the whole robot rises or sinks, the
arms' posture (and so each hand's grip) unchanged. A heavy bag's lift, its heft, its lowering."""

from __future__ import annotations

import numpy as np

from flight.robot.description import command_speeds
from flight.robot.joints import CARRIAGE_JOINTS
from flight.task_library.motion import MIN_JERK_PEAK, min_jerk_trajectory
from flight.taskforce import Task

__all__ = ["Z_JOINT", "move_slide", "slide_z", "stopped_by_fault"]

Z_JOINT = CARRIAGE_JOINTS[2]


def slide_z(task: Task) -> float:
    """Where the slide stands, by its encoder."""
    return float(task.services.robot.joint_state().get(Z_JOINT))


def move_slide(task: Task, z: float, speed_share: float) -> None:
    """A smooth move of the slide from where it stands to ``z``, at ``speed_share`` of its
    command speed at the peak (at least 1 s)."""
    here = slide_z(task)
    speed = speed_share * command_speeds((Z_JOINT,))[0]
    task.services.robot.start_trajectory(min_jerk_trajectory(
        (Z_JOINT,), np.array([here]), np.array([z]), max(1.0, MIN_JERK_PEAK * abs(z - here) / speed)))


def stopped_by_fault(task: Task, moving: bool) -> bool:
    """Finishes ``task`` failed ``fault`` on an e-stop, or on its motion aborted (``moving``:
    one of its own is under way); True if it did."""
    robot = task.services.robot
    if robot.fault_state().estop:
        task.finish("failed", reason="fault", detail="; ".join(robot.fault_state().faults) or "software e-stop")
        return True
    status = robot.trajectory_status()
    if moving and status.aborted_reason:
        task.finish("failed", reason="fault", detail=status.aborted_reason)
        return True
    return False
