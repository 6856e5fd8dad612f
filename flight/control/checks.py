"""Execution checks by the robot's own senses: where the hand is (pinocchio FK from the joint
encoders), how hard the wrist pushes, what the touch pads feel, how far the measured joint
efforts are from what the motion alone needs (RNEA): a residual means something is pushing;
and whether a hand holds something: the weight its wrist carries over its tare, and the
fingers whose servos strain against what they closed on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flight.geometry import pose_error
from flight.planning.kinematics import Kinematics
from flight.robot.interface import JointState, Pose, Wrench

__all__ = ["ReachError", "reach_error", "force_magnitude", "touch_total", "effort_residual", "carried_weight",
           "finger_strain", "WristTare"]


@dataclass(frozen=True)
class ReachError:
    position: float  # m
    angle: float  # rad
    reached: Pose

    def within(self, position: float, angle: float) -> bool:
        return self.position <= position and self.angle <= angle


@dataclass(frozen=True)
class WristTare:
    """A wrist sensor's reading with the hand free and still: its mean force (N, base frame),
    the standard deviation of the vertical force over the reading (N) and its mean torque (N m,
    base frame, about the sensor)."""

    force: np.ndarray
    noise: float
    stamp: float
    torque: np.ndarray


def reach_error(kin: Kinematics, state: JointState, site: str, target: Pose) -> ReachError:
    """The site's pose from the encoders (the robot's own FK) against the target."""
    reached = kin.site_pose(kin.q_of(state), site)
    dp, da = pose_error(reached, target)
    return ReachError(dp, da, reached)


def force_magnitude(wrench: Wrench) -> float:
    return float(np.linalg.norm(wrench.force))


def touch_total(touch: dict[str, float], pads: tuple[str, ...]) -> float:
    return float(sum(touch.get(p, 0.0) for p in pads))


def effort_residual(
    kin: Kinematics,
    state: JointState,
    joints: tuple[str, ...],
    acceleration: np.ndarray,
) -> np.ndarray:
    """|measured - expected| effort per joint of ``joints``; expected = RNEA at the measured
    position and velocity with the commanded acceleration, gravity included (the joints carry
    their links' weight: the drives' torque holds it)."""
    q, v = kin.q_of(state), kin.v_of(state)
    a = np.zeros(kin.model.nv)
    idx = kin.v_indices(joints)
    a[idx] = acceleration
    tau = kin.rnea(q, v, a)
    measured = np.array([state.effort[state.names.index(n)] for n in joints])
    return np.abs(measured - tau[idx])


def carried_weight(force: np.ndarray, tare: np.ndarray) -> float:
    """The weight (N) a hand carries: the upward force it exerts on what it holds (wrist force,
    base frame, +z up) over its tare, the same sensor's reading with the hand free."""
    return float(np.asarray(force, dtype=float)[2] - np.asarray(tare, dtype=float)[2])


def finger_strain(state: JointState, fingers: dict[str, tuple[str, ...]]) -> dict[str, float]:
    """Per finger, the summed |effort| (N m) of its joints: a finger closed on something strains
    its servos against it; closed on nothing, it rests at its target and strains nothing."""
    return {finger: float(sum(abs(state.effort[state.names.index(n)]) for n in joints))
            for finger, joints in fingers.items()}
