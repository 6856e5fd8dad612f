"""Joint moves of the mission: going to a named station (carriage, waist, neck, arm postures),
each joint within its speed limit (the robot description's).

Time is not advanced here: the flight loop lets ``Services.tick_dt`` pass after every engine
tick while a Task runs, so two Tasks running at once never double the physics."""

from __future__ import annotations

import numpy as np

from flight.robot.description import command_speeds
from flight.robot.interface import JointTrajectory
from flight.taskforce import ElementEvent, Param, Task, register_task
from shared.states import ElementState

__all__ = ["MIN_JERK_PEAK", "MoveToStation", "min_jerk_trajectory"]

MIN_JERK_PEAK = 1.875  # a minimum-jerk move's peak speed, in multiples of its mean speed


def min_jerk_trajectory(names: tuple[str, ...], q0: np.ndarray, q1: np.ndarray, duration: float,
                        rate_hz: float = 20.0) -> JointTrajectory:
    """A minimum-jerk joint move from ``q0`` to ``q1`` (smooth start and stop)."""
    n = max(2, int(np.ceil(duration * rate_hz)) + 1)
    t = np.linspace(0.0, duration, n)
    s = t / duration
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return JointTrajectory(names, t, q0[None, :] + blend[:, None] * (q1 - q0)[None, :])


@register_task("move_to_station")
class MoveToStation(Task):
    """Moves the named joints to a station of the map file, watching faults and tracking."""

    outcomes = ("done", "failed")
    params = (
        Param("station", str, required=True, doc="a key of ops/map.yaml `stations`"),
        Param("speed", float, 1.0, (0.05, 1.0), doc="share of each joint's command speed the move may use"),
        Param("tolerance", float, 0.02, (0.001, 0.5), doc="final joint error allowed (rad or m)"),
    )
    repeat_safe = True  # going to a posture again from wherever the robot is does no harm

    def on_start(self, event: ElementEvent) -> str | None:
        goal = self.goal_joints()
        if goal is None:
            return None
        self._names = tuple(goal)
        self._goal = np.array([goal[n] for n in self._names], dtype=float)
        self._begin()
        return None

    def goal_joints(self) -> dict[str, float] | None:
        """The joint targets of this move; None after finishing the Task as failed."""
        station = self.services.stations.get(self.p["station"])
        if station is None:
            known = ", ".join(sorted(self.services.stations))
            self.finish("failed", reason="bad_station", detail=f"no station {self.p['station']!r} (known: {known})")
            return None
        return dict(station)

    def _begin(self) -> None:
        robot = self.services.robot
        state = robot.joint_state()
        q0 = np.array([state.get(n) for n in self._names])
        speeds = self.p["speed"] * np.array(command_speeds(self._names))
        duration = max(1.0, MIN_JERK_PEAK * float(np.max(np.abs(self._goal - q0) / speeds)))
        robot.start_trajectory(min_jerk_trajectory(self._names, q0, self._goal, duration))
        self._deadline = self.now + 2 * duration + 5.0

    def update(self) -> str | None:
        robot = self.services.robot
        fault = robot.fault_state()
        if fault.estop:
            self.finish("failed", reason="fault", detail="; ".join(fault.faults) or "software e-stop")
            return None
        status = robot.trajectory_status()
        if status.aborted_reason:
            self.finish("failed", reason="fault", detail=status.aborted_reason)
            return None
        if status.active:
            if self.now > self._deadline:
                robot.stop()
                self.finish("failed", reason="timeout", detail="station move did not finish")
            return None
        state = robot.joint_state()
        err = float(np.max(np.abs(np.array([state.get(n) for n in self._names]) - self._goal)))
        if err > self.p["tolerance"]:
            if self.now <= self._deadline:
                return None  # settling
            self.finish("failed", reason="tracking_error", detail=f"{err:.3f} from the station posture")
            return None
        return "done"

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        self._begin()

    def on_terminate(self, state: ElementState) -> None:
        if state is not ElementState.SUCCEEDED:
            self.services.robot.stop()
