"""The robot's drive limits: how fast each joint may move and how much torque its drive gives.

R2 works slowly (arm joints 10-25 deg/s, fingers close in about a second) and its rig, ARGOS,
follows the robot at walking pace; these figures are the robot's, so the controller enforces
them, the planner plans within them and the benchmark measures against them. The torques hold
the arm with a 15 kg bag at the palm in the mission's postures (R2 carries ~9 kg per arm; the
bag rests partly on the shelf while it is drawn out); tests/robot checks that against gravity.

The rig also lifts: ARGOS follows the robot in three dimensions, so the carriage has a vertical
slide whose drive carries the whole robot (243 kg, 2.4 kN) and a bag in its hand; its range,
from the floor-standing height up to the upper shelf's working height and a little beyond, is
the one figure both the simulation's joint and the autonomy's standing places use.

Names follow docs/contracts.md ("The robot model"). Units: rad/s and N m for hinges, m/s and N
for the carriage's slides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ARM_PAYLOAD_N", "CARRIAGE_Z_RANGE", "COMMAND_FRACTION", "JointLimit", "LIMITS", "command_speeds", "limit"]

# The planner and the station moves command at most this share of a joint's speed limit; the
# controller's rate limit sits at the same share, so the servo's lag and overshoot (and a
# contact letting go) have headroom below the limit itself.
COMMAND_FRACTION = 0.9

# N: what one arm is rated to carry, R2's ~9 kg: a bag heavier than that is never hung on one
# hand (its hook held 15 kg only marginally and let a 10.9 kg bag go as the slide lifted it)
ARM_PAYLOAD_N = 9.0 * 9.81

# m: the carriage's vertical slide, 0 where the robot stands on the floor (its waist 1.0 m up);
# the upper shelf is 0.83 m above the lower one
CARRIAGE_Z_RANGE = (0.0, 0.9)


@dataclass(frozen=True)
class JointLimit:
    speed: float  # rad/s (m/s for a slide) the joint never exceeds
    torque: float  # N m (N for a slide) the drive gives at most

    def __post_init__(self) -> None:
        if not (self.speed > 0 and self.torque > 0):
            raise ValueError(f"joint limits must be positive, got {self}")

    @property
    def command_speed(self) -> float:
        """The fastest a command may ask of the joint (rad/s or m/s)."""
        return COMMAND_FRACTION * self.speed


def _dps(deg_s: float, torque: float) -> JointLimit:
    return JointLimit(math.radians(deg_s), torque)


_ARM = {
    "joint0": _dps(25, 200.0), "joint1": _dps(25, 200.0), "joint2": _dps(25, 120.0),
    "joint3": _dps(25, 120.0), "joint4": _dps(25, 60.0),
    "wrist_pitch": _dps(40, 30.0), "wrist_yaw": _dps(40, 30.0),
}
# Fingers: ~92 deg/s, so a POWER close (index 1.55 rad) takes about a second, like R2's.
_FINGER_SPEED = 1.6
_HAND_TORQUE = {
    "thumb_0": 4.0, "thumb_1": 4.0, "thumb_2": 3.0, "thumb_3": 3.0,
    "index_0": 5.0, "index_1": 4.0, "index_2": 3.0,
    "middle_0": 4.0, "middle_1": 3.0, "middle_2": 2.0,
    "ring_0": 4.0, "little_0": 4.0,
}


def _table() -> dict[str, JointLimit]:
    out = {
        "carriage_x": JointLimit(0.1, 3000.0),
        "carriage_y": JointLimit(0.1, 3000.0),
        "carriage_z": JointLimit(0.1, 6000.0),  # the robot's weight, a held bag's and the headroom of x and y
        "carriage_yaw": _dps(10, 2000.0),
        "waist": _dps(10, 400.0),
        "neck_0": _dps(30, 40.0), "neck_1": _dps(30, 40.0), "neck_2": _dps(30, 40.0),
    }
    for p in ("r_", "l_"):
        out.update({p + s: lim for s, lim in _ARM.items()})
        out.update({p + s: JointLimit(_FINGER_SPEED, t) for s, t in _HAND_TORQUE.items()})
    return out


LIMITS: dict[str, JointLimit] = _table()


def limit(name: str) -> JointLimit:
    """The limits of one joint; a clear error for a name the robot does not have."""
    try:
        return LIMITS[name]
    except KeyError:
        raise KeyError(f"no joint {name!r} in the robot description") from None


def command_speeds(names: tuple[str, ...] | list[str]) -> list[float]:
    """The commandable speed of each named joint, in order."""
    return [limit(n).command_speed for n in names]
