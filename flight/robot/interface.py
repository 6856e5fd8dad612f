"""The robot interface: the only door between the autonomy and the body.

Everything the autonomy knows about the world comes through here: joint encoders, carriage
odometry, camera images, touch and wrist force/torque, fault state. The MuJoCo implementation
(:mod:`flight.robot.sim`) sits behind it; a real robot could replace it. Ground truth of the
world (true object poses, strap state) is *not* reachable from this interface; it lives in
:mod:`flight.robot.sim.oracle`, which only ``scenarios/`` and tests import.

Conventions (see docs/contracts.md):
* metres, radians, newtons; quaternions are ``(w, x, y, z)``;
* ``base`` frame: the carriage body, +x forward, +y left, +z up;
* ``odom`` frame: where the carriage frame was at zero carriage joints; the carriage joint
  encoders give the base pose in odom;
* camera frames use the OpenCV optical convention: +x right, +y down, +z along the view.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Literal, Protocol, runtime_checkable

import numpy as np

Side = Literal["left", "right"]


class RobotFault(RuntimeError):
    """A command was refused: the software e-stop is latched (reset it once the cause is gone)."""


class CameraDropout(RuntimeError):
    """The camera delivered no image (a dropout); try again later."""


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position (3,) and unit quaternion (w, x, y, z)."""

    position: np.ndarray
    quaternion: np.ndarray

    @staticmethod
    def identity() -> "Pose":
        return Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))


@dataclass(frozen=True)
class JointState:
    """Encoder readings at ``stamp`` (mission time)."""

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    stamp: float

    def get(self, name: str) -> float:
        return float(self.position[self.names.index(name)])


@dataclass(frozen=True)
class CameraIntrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraFrame:
    """One image with what is needed to turn pixels into the robot frame."""

    camera: str
    image: np.ndarray  # (H, W, 3) uint8 RGB
    intrinsics: CameraIntrinsics
    pose_in_base: Pose  # optical frame in the base frame, from the robot's own kinematics
    base_in_odom: Pose  # carriage odometry at capture time
    stamp: float


@dataclass(frozen=True)
class Wrench:
    """Force (N) and torque (N m) measured at a wrist sensor, expressed in the base frame."""

    force: np.ndarray
    torque: np.ndarray
    stamp: float


class HandPreset(str, Enum):
    OPEN = "open"
    PINCH = "pinch"
    POWER = "power"
    POINT = "point"  # index extended, others curled: for pressing buttons
    UNHOOK = "unhook"  # knuckles bent, outer links straight: fingers straight out of the palm, to slide off a bar
    HOOK = "hook"  # index and middle straight, the rest folded: a hook beside the other hand on one bar


@dataclass(frozen=True)
class JointTrajectory:
    """Timed joint-space waypoints; the controller interpolates between them."""

    joint_names: tuple[str, ...]
    times: np.ndarray  # (N,) seconds from start, strictly increasing, times[0] == 0
    positions: np.ndarray  # (N, len(joint_names))


@dataclass(frozen=True)
class TrajectoryStatus:
    active: bool
    progress: float  # 0..1 of the trajectory's duration
    tracking_error: float  # max |q_cmd - q| over the commanded joints (rad or m)
    aborted_reason: str | None = None  # set when the controller stopped it (e.g. e-stop)


@dataclass(frozen=True)
class FaultState:
    estop: bool
    faults: tuple[str, ...] = field(default=())


@runtime_checkable
class RobotInterface(Protocol):
    """What the autonomy may use. Time moves only through :meth:`advance`."""

    def joint_names(self) -> tuple[str, ...]: ...

    def joint_state(self) -> JointState: ...

    def base_in_odom(self) -> Pose: ...

    def camera_names(self) -> tuple[str, ...]: ...

    def capture(self, camera: str) -> CameraFrame: ...

    def command_positions(self, names: tuple[str, ...], positions: np.ndarray) -> None:
        """Set position targets the controller goes to and holds (joint range, speed and torque
        limits enforced: a jump is followed at the joints' speed limits)."""
        ...

    def start_trajectory(self, trajectory: JointTrajectory) -> None:
        """Begin following ``trajectory``; progress is made by :meth:`advance`."""
        ...

    def trajectory_status(self) -> TrajectoryStatus: ...

    def stop(self) -> None:
        """Cancel any trajectory and hold the current position."""
        ...

    def set_hand(self, side: Side, preset: HandPreset, effort: float = 1.0) -> None:
        """Drive a hand to a preset with a grip effort in 0..1."""
        ...

    def set_arm_stiffness(self, side: Side, stiffness: float) -> None:
        """Scale one arm's joint stiffness to ``stiffness`` (0.05..1) of its nominal: contact
        motions run soft (impedance control), so a misplaced press or a snagged pull meets a
        spring, not a rigid arm; 1 for free motions. Gravity stays compensated either way."""
        ...

    def touch(self, side: Side) -> dict[str, float]:
        """Normal force (N) per touch pad of one hand: palm, thumb and each fingertip."""
        ...

    def wrist_wrench(self, side: Side) -> Wrench: ...

    def fault_state(self) -> FaultState: ...

    def reset(self) -> None:
        """Clear faults and the software e-stop after the cause is gone."""
        ...

    def now(self) -> float:
        """Mission time (s)."""
        ...

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass: the simulation steps physics; a real robot waits."""
        ...
