"""The robot's MJCF: an R2-like upper body on a lifting carriage, written by the project.

One root body, ``carriage`` (slide x, slide y, slide z, hinge yaw: the paper's gravity-offload
rig, which follows the robot in three dimensions),
carries the pedestal, the waist, the torso, a 3-DoF neck with a stereo camera pair, and two
7-DoF arms with R2's joint order, limits and segment lengths (upper arm and forearm 0.36 m),
each ending in a 12-joint hand. The same text serves MuJoCo (the world adds the rack and bag)
and pinocchio / the planner (``robot_mjcf()``: robot only, root body first).

Kinematic zero: arms hang down; at ``joint2 = -90 deg`` and ``joint4 = +90 deg`` the arm has no
net twist (R2's odd ranges, -258..-19 and -88..268 deg, are centred on those values), the elbow
flexes forward with negative angles and the palm faces the body. ``joint0`` > 0 raises the arm
forward, ``joint1`` < 0 abducts it; wrist pitch > 0 flexes the palm; wrist yaw < 0 (to -43 deg)
is the ulnar deviation (towards the little finger), > 0 (to 9 deg) the radial one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot import description
from flight.robot.joints import (ARM_JOINTS, CAMERAS, CARRIAGE_JOINTS, HAND_JOINTS, JOINT_NAMES, NECK_JOINTS,
                                 ROBOT_SITES, TOUCH_PADS, WAIST_JOINT)

__all__ = [
    "ARM_JOINTS",
    "CAMERAS",
    "CAMERA_FOVY_DEG",
    "CAMERA_HEIGHT",
    "CAMERA_WIDTH",
    "CARRIAGE_JOINTS",
    "HAND_JOINTS",
    "HOME_POSTURE",
    "JOINT_NAMES",
    "NECK_JOINTS",
    "ROBOT_SITES",
    "TOUCH_PADS",
    "WAIST_JOINT",
    "JointSpec",
    "joint_specs",
    "robot_element",
    "robot_mjcf",
]


CAMERA_WIDTH, CAMERA_HEIGHT = 640, 480
CAMERA_FOVY_DEG = 50.0  # a 6 mm lens on a 1/3" sensor, about; both markers fit at 0.6-1.0 m
STEREO_BASELINE = 0.0977  # m, R2's head cameras

UPPER_ARM = 0.36
FOREARM = 0.36
SHOULDER_Y = 0.22  # shoulder centre off the torso's mid-plane
SHOULDER_Z = 0.45  # above the waist joint
WAIST_Z = 1.0  # waist joint above the floor (the carriage pedestal), the carriage lowered

# Robot geoms collide with the world (contype 2 meets the world's conaffinity 3) but never
# with each other or the floor (conaffinity 0).
_ROBOT_CONTACT = {"contype": "2", "conaffinity": "0"}


@dataclass(frozen=True)
class JointSpec:
    """What the controller needs per actuated joint: position limits, servo stiffness, and the
    drive's torque and speed limits (from the robot description)."""

    name: str
    lower: float
    upper: float
    kp: float
    force: float  # N m (N): the drive's torque limit
    speed: float  # rad/s (m/s): the joint's speed limit


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return math.radians(lo), math.radians(hi)


# name suffix -> (limits rad, kp, armature, damping); speed and torque limits are the robot
# description's (flight/robot/description.py)
_ARM_DYN = {
    "joint0": (_deg(-162, 162), 1500.0, 0.3, 2.0),
    "joint1": (_deg(-96, 25), 1500.0, 0.3, 2.0),
    "joint2": (_deg(-258, -19), 800.0, 0.2, 1.0),
    "joint3": (_deg(-160, 0), 800.0, 0.2, 1.0),
    "joint4": (_deg(-88, 268), 300.0, 0.08, 0.5),
    "wrist_pitch": (_deg(-46, 46), 150.0, 0.04, 0.3),
    "wrist_yaw": (_deg(-43, 9), 150.0, 0.04, 0.3),
}
_NECK_DYN = {
    "neck_0": (_deg(-40, 10), 200.0, 0.05, 0.5),
    "neck_1": (_deg(-70, 70), 200.0, 0.05, 0.5),
    "neck_2": (_deg(-40, 10), 200.0, 0.05, 0.5),
}
_WAIST_DYN = (_deg(-160, 160), 4000.0, 1.0, 10.0)
_CARRIAGE_DYN = {
    "carriage_x": ((-3.0, 3.0), 40000.0, 0.0, 500.0),
    "carriage_y": ((-3.0, 3.0), 40000.0, 0.0, 500.0),
    "carriage_z": (description.CARRIAGE_Z_RANGE, 40000.0, 0.0, 500.0),
    "carriage_yaw": (_deg(-180, 180), 20000.0, 0.0, 300.0),
}
# Hand joints: limits and a small stiff-enough servo; grip effort scales the torque limit.
_HAND_FLEX = (-0.1, 1.6)
_HAND_DYN = {
    "thumb_0": ((0.0, 1.6), 3.0),
    "thumb_1": ((-0.3, 0.7), 3.0),
    "thumb_2": ((-0.1, 1.3), 2.0),
    "thumb_3": ((-0.1, 1.3), 2.0),
    "index_0": (_HAND_FLEX, 6.0),
    "index_1": (_HAND_FLEX, 4.0),
    "index_2": ((-0.1, 1.3), 3.0),
    "middle_0": (_HAND_FLEX, 3.0),
    "middle_1": (_HAND_FLEX, 2.0),
    "middle_2": ((-0.1, 1.3), 1.5),
    "ring_0": (_HAND_FLEX, 3.0),
    "little_0": (_HAND_FLEX, 3.0),
}


def joint_specs() -> dict[str, JointSpec]:
    """Limits, gains, speed and torque limits of every actuated joint, by joint name."""
    out: dict[str, JointSpec] = {}

    def add(name: str, lim: tuple[float, float], kp: float) -> None:
        drive = description.limit(name)
        out[name] = JointSpec(name, lim[0], lim[1], kp, drive.torque, drive.speed)

    for name, (lim, kp, _, _) in _CARRIAGE_DYN.items():
        add(name, lim, kp)
    add(WAIST_JOINT, _WAIST_DYN[0], _WAIST_DYN[1])
    for name, (lim, kp, _, _) in _NECK_DYN.items():
        add(name, lim, kp)
    for p in ("r_", "l_"):
        for s, (lim, kp, _, _) in _ARM_DYN.items():
            add(p + s, lim, kp)
        for s, (lim, kp) in _HAND_DYN.items():
            add(p + s, lim, kp)
    return out


# --------------------------------------------------------------------------- xml helpers

def _f(*vals: float) -> str:
    return " ".join(f"{v:.10g}" for v in vals)


class _Side:
    """Mirrors right-side geometry to the left: y -> -y; axes and rotations as pseudo-vectors."""

    def __init__(self, side: str) -> None:
        self.prefix = "r_" if side == "right" else "l_"
        self.m = 1.0 if side == "right" else -1.0

    def p(self, x: float, y: float, z: float) -> str:
        return _f(x, self.m * y, z)

    def axis(self, a: float, b: float, c: float) -> str:
        return _f(self.m * a, b, self.m * c)

    def quat(self, q: np.ndarray) -> str:
        w, x, y, z = q
        return _f(w, self.m * x, y, self.m * z)

    def fromto(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> str:
        return self.p(*a) + " " + self.p(*b)


def _quat_from_matrix(cols: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(cols).as_quat()
    return np.array([w, x, y, z])


def _quat_axis_angle(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    x, y, z, w = Rotation.from_rotvec(np.asarray(axis, float) * angle).as_quat()
    return np.array([w, x, y, z])


def _body(parent: ET.Element, name: str, pos: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, "body", name=name, pos=pos, **attrs)


def _geom(parent: ET.Element, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, "geom", **{**_ROBOT_CONTACT, **attrs})


def _joint(parent: ET.Element, name: str, axis: str, lim: tuple[float, float], armature: float,
           damping: float, jtype: str = "hinge") -> ET.Element:
    return ET.SubElement(parent, "joint", name=name, type=jtype, axis=axis, range=_f(*lim),
                         armature=_f(armature), damping=_f(damping), limited="true")


# --------------------------------------------------------------------------- the hand

# Palm frame in the last wrist link at the arm's zero (arm hanging): fingers down, palm normal
# towards the body's mid-plane (+y for the right arm), so +y of the palm points backwards.
_HAND_QUAT = _quat_from_matrix(np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]]))
_FLEX_AXIS = (0.0, -1.0, 0.0)  # in a finger's frame: positive angles curl towards the palm (+z)
_FINGER_R = 0.0085
# finger -> (base y in the palm frame (right hand; thumb side is -y), link lengths)
_FINGERS = {
    "index": (-0.027, (0.045, 0.028, 0.024)),
    "middle": (-0.009, (0.048, 0.030, 0.025)),
}
_SINGLE_FINGERS = {"ring": (0.009, 0.045, 0.042), "little": (0.027, 0.040, 0.036)}
_PALM_X = 0.10  # finger bases
_HAND_ARMATURE, _HAND_DAMPING = 0.002, 0.02


def _hand_joint(parent: ET.Element, s: _Side, suffix: str, axis: tuple[float, float, float]) -> None:
    lim, _ = _HAND_DYN[suffix]
    _joint(parent, s.prefix + suffix, s.axis(*axis), lim, _HAND_ARMATURE, _HAND_DAMPING)


def _touch_site(parent: ET.Element, s: _Side, pad: str, pos: tuple[float, float, float], r: float) -> None:
    ET.SubElement(parent, "site", name=f"{s.prefix}touch_{pad}", type="sphere", size=_f(r),
                  pos=s.p(*pos), rgba="0.9 0.3 0.3 0.15", group="4")


def _hand(parent: ET.Element, s: _Side) -> None:
    p = s.prefix
    hand = _body(parent, f"{p}hand", s.p(0, 0, -0.02), quat=s.quat(_HAND_QUAT))
    ET.SubElement(hand, "site", name=f"{p}wrist_ft", pos="0 0 0", size="0.01", group="4")
    _geom(hand, name=f"{p}palm_geom", type="box", pos=s.p(0.055, 0, 0), size=_f(0.045, 0.043, 0.014),
          mass="0.6", rgba="0.85 0.85 0.8 1", friction="1.0 0.02 0.001")
    _geom(hand, name=f"{p}wrist_flange", type="cylinder", pos="0 0 0", size=_f(0.035, 0.012),
          quat=s.quat(_quat_axis_angle((0, 1, 0), math.pi / 2)), mass="0.15", rgba="0.3 0.3 0.3 1")
    ET.SubElement(hand, "site", name=f"{p}palm", pos=s.p(0.055, 0, 0.014), size="0.01", group="4")
    ET.SubElement(hand, "site", name=f"{p}touch_palm", type="box", pos=s.p(0.055, 0, 0.014),
                  size=_f(0.046, 0.044, 0.008), rgba="0.9 0.3 0.3 0.15", group="4")
    for finger, (y, lengths) in _FINGERS.items():
        body = hand
        x0 = _PALM_X
        for i, length in enumerate(lengths):
            body = _body(body, f"{p}{finger}{i}", s.p(x0, y if i == 0 else 0, 0))
            _hand_joint(body, s, f"{finger}_{i}", _FLEX_AXIS)
            _geom(body, name=f"{p}{finger}{i}_geom", type="capsule", size=_f(_FINGER_R),
                  fromto=s.fromto((0, 0, 0), (length, 0, 0)), mass="0.02", rgba="0.8 0.8 0.75 1",
                  friction="1.0 0.02 0.001")
            x0, y = length, 0.0
        _touch_site(body, s, finger, (lengths[-1], 0, 0), 0.013)
        if finger == "index":
            # the pushing point: fingertip, +z out of the tip (along the straight finger)
            ET.SubElement(body, "site", name=f"{p}point", pos=s.p(lengths[-1] + _FINGER_R, 0, 0),
                          quat=s.quat(_quat_axis_angle((0, 1, 0), math.pi / 2)), size="0.005", group="4")
    for finger, (y, l1, l2) in _SINGLE_FINGERS.items():
        b1 = _body(hand, f"{p}{finger}0", s.p(_PALM_X, y, 0))
        _hand_joint(b1, s, f"{finger}_0", _FLEX_AXIS)
        _geom(b1, name=f"{p}{finger}0_geom", type="capsule", size=_f(_FINGER_R),
              fromto=s.fromto((0, 0, 0), (l1, 0, 0)), mass="0.02", rgba="0.8 0.8 0.75 1",
              friction="1.0 0.02 0.001")
        # the distal part is one rigid, pre-curled segment (R2's ring and little have 1 DoF)
        b2 = _body(b1, f"{p}{finger}1", s.p(l1, 0, 0), quat=s.quat(_quat_axis_angle(_FLEX_AXIS, 0.7)))
        _geom(b2, name=f"{p}{finger}1_geom", type="capsule", size=_f(_FINGER_R),
              fromto=s.fromto((0, 0, 0), (l2, 0, 0)), mass="0.02", rgba="0.8 0.8 0.75 1",
              friction="1.0 0.02 0.001")
        _touch_site(b2, s, finger, (l2, 0, 0), 0.013)
    # thumb: roll (opposition) about the palm's long axis, abduction, two flexions
    t0 = _body(hand, f"{p}thumb0", s.p(0.03, -0.04, 0.0))
    _hand_joint(t0, s, "thumb_0", (-1.0, 0.0, 0.0))
    _geom(t0, name=f"{p}thumb0_geom", type="sphere", size=_f(0.012), mass="0.03", rgba="0.8 0.8 0.75 1")
    t1 = _body(t0, f"{p}thumb1", "0 0 0", quat=s.quat(_quat_axis_angle((0, 0, 1), math.atan2(-0.8, 0.6))))
    _hand_joint(t1, s, "thumb_1", (0.0, 0.0, 1.0))
    _geom(t1, name=f"{p}thumb1_geom", type="capsule", size=_f(0.0095), fromto=s.fromto((0, 0, 0), (0.04, 0, 0)),
          mass="0.025", rgba="0.8 0.8 0.75 1", friction="1.0 0.02 0.001")
    t2 = _body(t1, f"{p}thumb2", s.p(0.04, 0, 0))
    _hand_joint(t2, s, "thumb_2", _FLEX_AXIS)
    _geom(t2, name=f"{p}thumb2_geom", type="capsule", size=_f(0.009), fromto=s.fromto((0, 0, 0), (0.032, 0, 0)),
          mass="0.02", rgba="0.8 0.8 0.75 1", friction="1.0 0.02 0.001")
    t3 = _body(t2, f"{p}thumb3", s.p(0.032, 0, 0))
    _hand_joint(t3, s, "thumb_3", _FLEX_AXIS)
    _geom(t3, name=f"{p}thumb3_geom", type="capsule", size=_f(0.0085), fromto=s.fromto((0, 0, 0), (0.028, 0, 0)),
          mass="0.015", rgba="0.8 0.8 0.75 1", friction="1.0 0.02 0.001")
    _touch_site(t3, s, "thumb", (0.028, 0, 0), 0.013)


# --------------------------------------------------------------------------- the arm

def _arm(torso: ET.Element, side: str) -> None:
    s = _Side(side)
    p = s.prefix
    col = "0.92 0.92 0.9 1"

    def dyn(suffix: str) -> tuple[tuple[float, float], float, float]:
        lim, _, arm, damp = _ARM_DYN[suffix]
        return lim, arm, damp

    b0 = _body(torso, f"{p}link0", s.p(0, -SHOULDER_Y, SHOULDER_Z))
    _joint(b0, f"{p}joint0", s.axis(0, -1, 0), *dyn("joint0"))
    _geom(b0, name=f"{p}shoulder_geom", type="cylinder", fromto=s.fromto((0, 0.02, 0), (0, -0.05, 0)),
          size="0.06", mass="2.0", rgba=col)
    b1 = _body(b0, f"{p}link1", s.p(0, -0.06, 0))
    _joint(b1, f"{p}joint1", s.axis(1, 0, 0), *dyn("joint1"))
    _geom(b1, name=f"{p}link1_geom", type="sphere", size="0.055", mass="1.5", rgba=col)
    b2 = _body(b1, f"{p}link2", "0 0 0")
    _joint(b2, f"{p}joint2", s.axis(0, 0, -1), *dyn("joint2"))
    _geom(b2, name=f"{p}upper_arm_geom", type="capsule", fromto=s.fromto((0, 0, -0.07), (0, 0, -0.30)),
          size="0.045", mass="3.5", rgba=col)
    b3 = _body(b2, f"{p}link3", s.p(0, 0, -UPPER_ARM))
    _joint(b3, f"{p}joint3", s.axis(1, 0, 0), *dyn("joint3"))
    _geom(b3, name=f"{p}elbow_geom", type="cylinder", fromto=s.fromto((-0.045, 0, 0), (0.045, 0, 0)),
          size="0.045", mass="1.0", rgba="0.6 0.6 0.62 1")
    b4 = _body(b3, f"{p}link4", s.p(0, 0, -0.06))
    _joint(b4, f"{p}joint4", s.axis(0, 0, -1), *dyn("joint4"))
    _geom(b4, name=f"{p}forearm_geom", type="capsule", fromto=s.fromto((0, 0, -0.02), (0, 0, -0.25)),
          size="0.04", mass="2.5", rgba=col)
    b5 = _body(b4, f"{p}link5", s.p(0, 0, -(FOREARM - 0.06)))
    _joint(b5, f"{p}wrist_pitch", s.axis(1, 0, 0), *dyn("wrist_pitch"))
    _geom(b5, name=f"{p}wrist_geom", type="sphere", size="0.03", mass="0.3", rgba="0.6 0.6 0.62 1")
    b6 = _body(b5, f"{p}link6", "0 0 0")
    _joint(b6, f"{p}wrist_yaw", s.axis(0, -1, 0), *dyn("wrist_yaw"))
    ET.SubElement(b6, "inertial", pos="0 0 0", mass="0.2", diaginertia="0.0002 0.0002 0.0002")
    _hand(b6, s)


# --------------------------------------------------------------------------- the whole robot

def _cameras(head: ET.Element) -> None:
    for name, y in (("head_left", STEREO_BASELINE / 2), ("head_right", -STEREO_BASELINE / 2)):
        # MuJoCo cameras look along -z with +y up: x_cam = -y_head, y_cam = +z_head
        ET.SubElement(head, "camera", name=name, pos=_f(0.10, y, 0.06), xyaxes="0 -1 0 0 0 1",
                      fovy=_f(CAMERA_FOVY_DEG), resolution=f"{CAMERA_WIDTH} {CAMERA_HEIGHT}")
        _geom(head, name=f"{name}_lens", type="cylinder", pos=_f(0.095, y, 0.06), size="0.012 0.01",
              quat=_f(*_quat_axis_angle((0, 1, 0), math.pi / 2)), rgba="0.05 0.05 0.05 1", mass="0.02",
              contype="0", conaffinity="0")


def robot_element() -> ET.Element:
    """The ``carriage`` body with the whole robot under it."""
    carriage = ET.Element("body", name="carriage", pos="0 0 0")
    for name, axis, jtype in (("carriage_x", "1 0 0", "slide"), ("carriage_y", "0 1 0", "slide"),
                              ("carriage_z", "0 0 1", "slide"), ("carriage_yaw", "0 0 1", "hinge")):
        lim, _, arm, damp = _CARRIAGE_DYN[name]
        _joint(carriage, name, axis, lim, arm, damp, jtype)
    _geom(carriage, name="carriage_platform", type="box", pos="0 0 0.07", size="0.35 0.3 0.05",
          mass="120", rgba="0.3 0.32 0.35 1")
    _geom(carriage, name="carriage_column", type="cylinder", fromto="-0.05 0 0.12 -0.05 0 0.92", size="0.09",
          mass="30", rgba="0.35 0.37 0.4 1")
    torso = _body(carriage, "torso", _f(0, 0, WAIST_Z))
    lim, _, arm, damp = _WAIST_DYN
    _joint(torso, WAIST_JOINT, "0 0 1", lim, arm, damp)
    _geom(torso, name="waist_geom", type="cylinder", fromto="-0.03 0 0 -0.03 0 0.12", size="0.12", mass="10",
          rgba="0.5 0.5 0.52 1")
    _geom(torso, name="chest_geom", type="box", pos="-0.04 0 0.36", size="0.12 0.17 0.22", mass="40",
          rgba="0.95 0.85 0.55 1")
    _geom(torso, name="backpack_geom", type="box", pos="-0.2 0 0.33", size="0.05 0.15 0.2", mass="15",
          rgba="0.9 0.9 0.88 1")
    n0 = _body(torso, "neck_link0", "0 0 0.62")
    for body, name, axis in ((n0, "neck_0", "0 -1 0"),):
        lim, _, arm, damp = _NECK_DYN[name]
        _joint(body, name, axis, lim, arm, damp)
    _geom(n0, name="neck_geom", type="cylinder", fromto="0 0 -0.04 0 0 0.05", size="0.04", mass="1", rgba="0.4 0.4 0.42 1")
    n1 = _body(n0, "neck_link1", "0 0 0.05")
    lim, _, arm, damp = _NECK_DYN["neck_1"]
    _joint(n1, "neck_1", "0 0 1", lim, arm, damp)
    ET.SubElement(n1, "inertial", pos="0 0 0", mass="0.3", diaginertia="0.0003 0.0003 0.0003")
    n2 = _body(n1, "head", "0 0 0.04")
    lim, _, arm, damp = _NECK_DYN["neck_2"]
    _joint(n2, "neck_2", "0 -1 0", lim, arm, damp)
    _geom(n2, name="head_geom", type="box", pos="0.02 0 0.07", size="0.08 0.11 0.08", mass="3",
          rgba="0.95 0.85 0.55 1")
    _cameras(n2)
    _arm(torso, "right")
    _arm(torso, "left")
    return carriage


def _actuators(root: ET.Element) -> None:
    act = ET.SubElement(root, "actuator")
    for spec in joint_specs().values():
        ET.SubElement(act, "position", name=f"{spec.name}_servo", joint=spec.name, kp=_f(spec.kp),
                      dampratio="1", ctrlrange=_f(spec.lower, spec.upper), ctrllimited="true",
                      forcerange=_f(-spec.force, spec.force), forcelimited="true")


def _sensors(root: ET.Element) -> None:
    sen = ET.SubElement(root, "sensor")
    for p in ("r_", "l_"):
        for pad in TOUCH_PADS:
            ET.SubElement(sen, "touch", name=f"{p}touch_{pad}", site=f"{p}touch_{pad}")
        ET.SubElement(sen, "force", name=f"{p}wrist_force", site=f"{p}wrist_ft")
        ET.SubElement(sen, "torque", name=f"{p}wrist_torque", site=f"{p}wrist_ft")


def robot_parts() -> tuple[ET.Element, list[ET.Element]]:
    """(root body, [actuator, sensor] sections) for a world builder to splice in."""
    holder = ET.Element("mujoco")
    _actuators(holder)
    _sensors(holder)
    return robot_element(), list(holder)


def compiler_and_options() -> list[ET.Element]:
    """The compiler, option and visual sections shared by the robot-only and world files."""
    compiler = ET.Element("compiler", angle="radian", autolimits="true")
    option = ET.Element("option", timestep="0.002", integrator="implicitfast", cone="elliptic",
                        impratio="5")
    visual = ET.Element("visual")
    ET.SubElement(visual, "global", offwidth=str(CAMERA_WIDTH), offheight=str(CAMERA_HEIGHT))
    ET.SubElement(visual, "quality", shadowsize="0", offsamples="0")
    return [compiler, option, visual]


def robot_mjcf() -> str:
    """Robot-only MJCF (one root body, ``carriage``, first in worldbody) for pinocchio and planners."""
    root = ET.Element("mujoco", model="r2_like")
    root.extend(compiler_and_options())
    world = ET.SubElement(root, "worldbody")
    body, sections = robot_parts()
    world.append(body)
    root.extend(sections)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def _home() -> dict[str, float]:
    q = {name: 0.0 for name in JOINT_NAMES}
    for p in ("r_", "l_"):
        q.update({f"{p}joint0": 0.2, f"{p}joint1": -0.15, f"{p}joint2": -math.pi / 2,
                  f"{p}joint3": -1.2, f"{p}joint4": math.pi / 2, f"{p}thumb_0": 0.2})
    return q


# The posture the robot wakes up in: arms bent in front of the body, hands open, at odom zero.
HOME_POSTURE: dict[str, float] = _home()
