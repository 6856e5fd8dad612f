"""Straight Cartesian lines of the end effector (approach, pull, retreat).

The site moves on a straight line with the orientation slerped from start to goal; IK is
solved at every step from the previous solution, so the joints follow continuously. The line
fails (with the fraction done) if a step cannot be solved within tolerance, the joints jump,
or a configuration collides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from flight.geometry import pose_from, rotation_of
from flight.affordance.template import Tolerance
from flight.control.outcome import Reason
from flight.planning.collision import CollisionChecker
from flight.planning.ik import IkSolver
from flight.robot.interface import Pose

__all__ = ["CartesianPath", "plan_line", "line_poses"]


@dataclass(frozen=True)
class CartesianPath:
    reason: Reason
    path: np.ndarray | None  # (K, n) joint values along the line, start first
    fraction: float  # of the line solved
    detail: str = ""


def line_poses(start: Pose, goal: Pose, *, step: float, angle_step: float) -> list[Pose]:
    """Poses from ``start`` (excluded) to ``goal`` (included) at most ``step`` m and
    ``angle_step`` rad apart."""
    p0, p1 = np.asarray(start.position), np.asarray(goal.position)
    r0, r1 = rotation_of(start), rotation_of(goal)
    k = max(1, int(np.ceil(max(np.linalg.norm(p1 - p0) / step, (r0.inv() * r1).magnitude() / angle_step))))
    slerp = Slerp([0.0, 1.0], Rotation.concatenate([r0, r1]))
    return [pose_from(p0 + (p1 - p0) * (j / k), slerp([j / k])[0]) for j in range(1, k + 1)]


def plan_line(
    ik: IkSolver,
    checker: CollisionChecker,
    site: str,
    start_q: np.ndarray,
    start_pose: Pose,
    goal: Pose,
    *,
    tolerance: Tolerance,
    allowed_objects: tuple[str, ...],
    step: float = 0.01,
    angle_step: float = np.deg2rad(3.0),
    max_joint_step: float = 0.5,
) -> CartesianPath:
    poses = line_poses(start_pose, goal, step=step, angle_step=angle_step)
    q = np.asarray(start_q, dtype=float)
    path = [q]
    for j, pose in enumerate(poses):
        res = ik.solve(
            site, pose, q, tolerance=tolerance, allowed_objects=allowed_objects, checker=checker, min_distance=checker.clearance,
            local=True,
        )
        done = j / len(poses)
        if not res.ok:
            # The goal itself unreachable is no_ik; failing on the way there is no_plan.
            last = j == len(poses) - 1
            reason = res.reason if (res.reason is Reason.COLLISION or last) else Reason.NO_PLAN
            return CartesianPath(reason, None, done, f"straight line stops at {done:.0%}: {res.detail}")
        assert res.q is not None
        jump = float(np.max(np.abs(res.q - q)))
        if jump > max_joint_step:
            return CartesianPath(Reason.NO_PLAN, None, done, f"straight line stops at {done:.0%}: joints jump {jump:.2f} rad")
        q = res.q
        path.append(q)
    return CartesianPath(Reason.SUCCESS, np.array(path), 1.0)
