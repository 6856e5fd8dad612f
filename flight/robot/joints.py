"""The robot's names, as the autonomy and the simulation both know them: its joints (carriage,
waist, neck, each arm, each hand), the sites the autonomy plans for, its cameras and touch pads
(docs/contracts.md, "The robot model"). The simulation builds its model with these names;
the autonomy never needs the model to know them.
"""

from __future__ import annotations

__all__ = ["ARM_JOINTS", "CAMERAS", "CARRIAGE_JOINTS", "CARRIAGE_SLIDES", "HAND_JOINTS", "JOINT_NAMES", "NECK_JOINTS",
           "PALM_SITES", "ROBOT_SITES", "TOUCH_PADS", "WAIST_JOINT", "WRIST_SITES"]

# the rig the robot hangs in: floor slides x and y and the vertical slide z (read by odometry),
# then the turn about z
CARRIAGE_SLIDES: tuple[str, ...] = ("carriage_x", "carriage_y", "carriage_z")
CARRIAGE_JOINTS: tuple[str, ...] = CARRIAGE_SLIDES + ("carriage_yaw",)
WAIST_JOINT = "waist"
NECK_JOINTS: tuple[str, ...] = ("neck_0", "neck_1", "neck_2")
_ARM_SUFFIXES = ("joint0", "joint1", "joint2", "joint3", "joint4", "wrist_pitch", "wrist_yaw")
ARM_JOINTS: dict[str, tuple[str, ...]] = {
    "right": tuple(f"r_{s}" for s in _ARM_SUFFIXES),
    "left": tuple(f"l_{s}" for s in _ARM_SUFFIXES),
}
_HAND_SUFFIXES = (
    "thumb_0", "thumb_1", "thumb_2", "thumb_3",
    "index_0", "index_1", "index_2",
    "middle_0", "middle_1", "middle_2",
    "ring_0", "little_0",
)
HAND_JOINTS: dict[str, tuple[str, ...]] = {
    "right": tuple(f"r_{s}" for s in _HAND_SUFFIXES),
    "left": tuple(f"l_{s}" for s in _HAND_SUFFIXES),
}
JOINT_NAMES: tuple[str, ...] = (
    CARRIAGE_JOINTS + (WAIST_JOINT,) + NECK_JOINTS + ARM_JOINTS["right"] + ARM_JOINTS["left"]
    + HAND_JOINTS["right"] + HAND_JOINTS["left"]
)
ROBOT_SITES: tuple[str, ...] = ("r_palm", "l_palm", "r_point", "l_point", "r_wrist_ft", "l_wrist_ft")
PALM_SITES: dict[str, str] = {"right": "r_palm", "left": "l_palm"}  # where a hand holds what it grasps
# where each wrist's force/torque sensor reads
WRIST_SITES: dict[str, str] = {"right": "r_wrist_ft", "left": "l_wrist_ft"}
CAMERAS: tuple[str, ...] = ("head_left", "head_right")
TOUCH_PADS: tuple[str, ...] = ("palm", "thumb", "index", "middle", "ring", "little")
