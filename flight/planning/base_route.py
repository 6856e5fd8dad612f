"""A route for the base (the carriage's x, y and yaw) from one standing place to another,
collision-free against the map and the planning scene, with what the hand holds carried along.

The arm is held as it is, so a held object moves rigidly with the base: its template (the
planning scene's instance, where perception last placed it) is moved with the carriage and
kept ``clearance`` from the map's boxes; the robot itself is kept clear of the map and the scene
as any plan is, within the world's contact margin (its contacts with the held object are not
obstacles). A straight route is tried
first; one that is not free is planned with OMPL (:class:`~flight.planning.planner.JointSpacePlanner`)
and re-checked densely. Timing within the joint limits is the caller's (the controller enforces
them too)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from flight.planning.collision import CollisionChecker
from flight.planning.planner import JointSpacePlanner
from flight.planning.world import ENV_PREFIX_MAP, ENV_PREFIX_SCENE, PlanningWorld
from flight.robot.interface import JointState

__all__ = ["BASE_JOINTS", "CarryChecker", "plan_base_route"]

BASE_JOINTS = ("carriage_x", "carriage_y", "carriage_yaw")
CHECK_STEP = 0.02  # m or rad between densely checked route points


def _base(q: np.ndarray) -> tuple[np.ndarray, float]:
    return np.array([q[0], q[1], 0.0]), float(q[2])


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class CarryChecker(CollisionChecker):
    """Validity of base configurations (:data:`BASE_JOINTS`) with the object ``held`` (a scene
    instance, or "" for none) moving with the base."""

    def __init__(self, world: PlanningWorld, held: str = "", *, clearance: float = 0.01,
                 held_clearance: float = 0.03) -> None:
        super().__init__(world, BASE_JOINTS, clearance=clearance, allowed_objects=(held,) if held else ())
        self.held_clearance = held_clearance
        m = self.model
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        self.map_geoms = [g for g, n in enumerate(names) if n.startswith(ENV_PREFIX_MAP)]
        self.held_geoms = list(world.object_geoms(held)) if held else []
        self._mocap = -1
        if held:
            self._mocap = int(m.body(ENV_PREFIX_SCENE + held).mocapid[0])
            position, yaw = _base(self.baseline[self.qadr])
            r0 = _rz(yaw).T
            # the held object in the base's floor frame at the start (it keeps that place)
            self._held_pos = r0 @ (self.data.mocap_pos[self._mocap] - position)
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, r0.reshape(9).copy())
            self._held_quat = np.empty(4)
            mujoco.mju_mulQuat(self._held_quat, quat, self.data.mocap_quat[self._mocap].copy())

    def _collide(self, q: np.ndarray) -> None:
        if self._mocap >= 0:
            position, yaw = _base(q)
            self.data.mocap_pos[self._mocap] = position + _rz(yaw) @ self._held_pos
            turn = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
            mujoco.mju_mulQuat(self.data.mocap_quat[self._mocap], turn, self._held_quat)
        super()._collide(q)

    def held_contact(self, clearance: float) -> tuple[str, str, float] | None:
        """The first (held geom, map box, distance) closer than ``clearance`` at the last collide."""
        for g in self.held_geoms:
            for b in self.map_geoms:
                d = mujoco.mj_geomDistance(self.model, self.data, int(g), int(b), clearance, None)
                if d < clearance:
                    return (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or "",
                            mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, b) or "", float(d))
        return None

    def valid(self, q: np.ndarray, clearance: float | None = None) -> bool:
        return super().valid(q, clearance) and self.held_contact(self.held_clearance) is None

    def why(self, q: np.ndarray) -> str:
        """What is in collision at ``q``, for the operator."""
        found = [str(c) for c in self.contacts(q)]
        held = self.held_contact(self.held_clearance)
        if held is not None:
            found.append(f"{held[0]} / {held[1]} at {held[2] * 1000:.1f} mm")
        return "; ".join(found) or "nothing"


def plan_base_route(world: PlanningWorld, state: JointState, goal: dict[str, float], *, held: str = "",
                    held_clearance: float = 0.03, planner: JointSpacePlanner | None = None) -> tuple[np.ndarray | None, str]:
    """A collision-free route ((M, 3) base configurations, start first) from the robot's ``state``
    to ``goal`` (:data:`BASE_JOINTS` values), the held object ``held_clearance`` from the map, or
    None and why."""
    world.sync()
    world.set_state(state)
    checker = CarryChecker(world, held, clearance=world.margin, held_clearance=held_clearance)
    clearance = world.margin
    start = np.array([state.get(n) for n in BASE_JOINTS], dtype=float)
    end = np.array([goal[n] for n in BASE_JOINTS], dtype=float)
    if not checker.valid(start):
        return None, f"the base is not clear where it stands: {checker.why(start)}"
    if not checker.valid(end):
        return None, f"the base would not be clear at the goal: {checker.why(end)}"
    straight = np.array([start, end])
    ok, _ = checker.check_path(straight, max_step=CHECK_STEP, clearance=clearance)
    if ok:
        return straight, ""
    lower, upper = world.joint_limits(BASE_JOINTS)
    found = (planner or JointSpacePlanner(time_limit=3.0, check_step=CHECK_STEP)).plan(checker, lower, upper, start, end)
    if not found.exact or found.path is None:
        return None, f"no collision-free route for the base ({found.status})"
    ok, bad = checker.check_path(found.path, max_step=CHECK_STEP, clearance=clearance)
    if not ok:
        return None, f"the planned route is not clear on re-check: {checker.why(bad)}"
    return found.path, ""
