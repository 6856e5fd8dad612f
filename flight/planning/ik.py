"""Inverse kinematics for one waypoint with mink (QP solver daqp, named explicitly).

Tasks: the site's frame target and a posture preference (stay near the start). Limits: joint
ranges, a step cap, and collision avoidance of the moving links against the map, the scene
(minus the object the motion may touch) and the rest of the robot. The solver works on a small
copy of the planning world in which every joint outside the group is frozen at its current
value (nv = 7 instead of 60: several times faster), rebuilt when those joints move. A waypoint that allows turning the hand about its approach axis is tried at the
turn nearest the current hand first. The result is checked: above a quarter of the waypoint
tolerance (position or angle), or in collision, it is a failure with a reason, never an
exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import mink
import mujoco
import numpy as np

from flight.geometry import compose, pose_error, rot_z, rotation_of
from flight.affordance.template import Tolerance
from flight.control.outcome import Reason
from flight.planning.collision import CollisionChecker, excluded_body_pairs, group_geom_masks
from flight.planning.world import ENV_PREFIX_SCENE, PlanningWorld
from flight.robot.interface import Pose

__all__ = ["IkResult", "IkSolver", "yaw_candidates"]

SOLVER = "daqp"


@dataclass(frozen=True)
class IkResult:
    reason: Reason
    q: np.ndarray | None  # group joint values
    position_error: float
    angle_error: float
    target: Pose | None  # the chosen target (after the yaw choice)
    iterations: int
    ms: float
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.reason is Reason.SUCCESS


def yaw_candidates(target: Pose, current: Pose, free_yaw: tuple[float, ...] | Literal["any"]) -> list[float]:
    """Turns about the target's +z, nearest the current hand orientation first."""
    if free_yaw == "any":
        rel = (rotation_of(target).inv() * rotation_of(current)).as_matrix()
        best = float(np.arctan2(rel[1, 0] - rel[0, 1], rel[0, 0] + rel[1, 1]))
        steps = np.deg2rad([0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180])
        return [best + s for s in steps]
    cur = rotation_of(current)
    return sorted(free_yaw, key=lambda y: ((rotation_of(compose(target, rot_z(y)))).inv() * cur).magnitude())


class IkSolver:
    """IK for the joints of ``group`` on the planning world's current model and scene."""

    def __init__(
        self,
        world: PlanningWorld,
        group: tuple[str, ...],
        *,
        posture_cost: float = 1e-3,
        max_iterations: int = 60,
        min_distance: float = 0.005,
        max_step: float = 0.3,
        seeds: int = 4,
        max_attempts: int = 12,
        budget_iterations: int = 600,
    ) -> None:
        self.world = world
        self.group = group
        self.posture_cost = posture_cost
        self.max_iterations = max_iterations
        self.min_distance = min_distance
        self.max_step = max_step  # rad per iteration
        self.max_attempts = max_attempts
        # a budget in iterations, not milliseconds: a loaded machine must not change the answer
        # (600 is about 150 ms of an unloaded 2-core machine)
        self.budget_iterations = budget_iterations
        lo, hi = world.joint_limits(group)
        rng = np.random.default_rng(7)  # fixed: the same request gives the same answer
        self.seeds = [lo + (hi - lo) * rng.uniform(0.2, 0.8, len(group)) for _ in range(seeds)]
        self._built_for = -1
        self._cache: list[tuple[np.ndarray, tuple[mujoco.MjModel, mink.Configuration, dict]]] = []
        self._cache_version = -1
        self.build_ms = 0.0  # the last rebuild of the small model (on scene or frozen-joint change)

    def _needs_build(self) -> bool:
        w = self.world
        if self._built_for != w.model_version:
            return True
        # The frozen joints (carriage, waist, hands...) moved since the small model was made.
        return bool(np.max(np.abs(w.qpos[self._frozen_adr] - self._frozen_at), initial=0.0) > 1e-3)

    def _build(self) -> None:
        """Make (or take from the cache) the small model for the world's current frozen joints:
        hand presets alternate during a task, so a few recent models are kept."""
        w = self.world
        group_adr = set(int(x) for x in w.joint_qadr(self.group))
        self._frozen_adr = np.array([i for i in range(len(w.qpos)) if i not in group_adr], dtype=int)
        self._frozen_at = w.qpos[self._frozen_adr].copy()
        if self._cache_version != w.model_version:
            self._cache, self._cache_version = [], w.model_version
        for frozen_at, entry in self._cache:
            if np.max(np.abs(frozen_at - self._frozen_at), initial=0.0) <= 1e-3:
                break
        else:
            m = w.frozen_model(self.group)
            entry = (m, mink.Configuration(m), {})
            self._cache = [(self._frozen_at, entry), *self._cache][:4]
        self.model, self.configuration, self._limits = entry
        self.qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in self.group], dtype=int)
        self._built_for = w.model_version

    def _limits_for(self, allowed_objects: tuple[str, ...], min_distance: float) -> list[mink.Limit]:
        key = (allowed_objects, min_distance)
        if key not in self._limits:
            self._limits[key] = self._make_limits(allowed_objects, min_distance)
        return self._limits[key]

    def _make_limits(self, allowed_objects: tuple[str, ...], min_distance: float) -> list[mink.Limit]:
        m = self.model
        mask = group_geom_masks(m, self.group)
        collides = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        allowed = {g for g in range(m.ngeom) if any(names[g].startswith(f"{ENV_PREFIX_SCENE}{o}/") for o in allowed_objects)}
        moving = [g for g in collides if mask[g]]
        still = set(g for g in collides if not mask[g] and g not in allowed)
        body = m.geom_bodyid
        excluded = excluded_body_pairs(m)
        # Moving links against the environment and the robot parts that stay put, and against
        # each other where the planned joints change their relative pose; never the body
        # pairs the world excludes (structural overlaps would pin the solver).
        pairs = [
            ([a], [b])
            for a in moving
            for b in sorted(still) + moving
            if (b in still or (a < b and mask[a] != mask[b]))
            and (int(body[a]), int(body[b])) not in excluded
            and (int(body[b]), int(body[a])) not in excluded
        ]
        # A cap on each iteration's joint step keeps the linearized collision limit honest.
        limits: list[mink.Limit] = [
            mink.ConfigurationLimit(m),
            mink.VelocityLimit(m, {n: self.max_step for n in self.group}),
        ]
        if pairs:
            limits.append(
                mink.CollisionAvoidanceLimit(
                    m,
                    geom_pairs=pairs,
                    minimum_distance_from_collisions=min_distance,
                    collision_detection_distance=0.05,
                )
            )
        return limits

    def solve(
        self,
        site: str,
        target: Pose,
        start: np.ndarray,
        *,
        tolerance: Tolerance,
        free_yaw: tuple[float, ...] | Literal["any"] = (0.0,),
        allowed_objects: tuple[str, ...] = (),
        checker: CollisionChecker | None = None,
        min_distance: float | None = None,
        local: bool = False,
    ) -> IkResult:
        """Solve from ``start`` (group joint values) with the world's baseline for the rest;
        ``min_distance`` overrides the kept distance to obstacles (lines near the object);
        ``local`` tries the start only (no other seeds or turns: a continuous line)."""
        t0 = time.perf_counter()
        w = self.world
        tb = time.perf_counter()
        if self._needs_build():
            self._build()
        limits = self._limits_for(allowed_objects, self.min_distance if min_distance is None else min_distance)
        setup = time.perf_counter() - tb
        if setup > 1e-3:
            self.build_ms = setup * 1e3
        t0 += setup  # the solve time excludes making the small model and its limits
        conf = self.configuration
        conf.data.mocap_pos[:] = w.data.mocap_pos
        conf.data.mocap_quat[:] = w.data.mocap_quat
        q0 = np.zeros(self.model.nq)
        q0[self.qadr] = start
        conf.update(q0)
        current = _site_pose(conf, site)
        posture = mink.PostureTask(self.model, cost=self.posture_cost)
        posture.set_target(q0)
        frame = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=1.0, lm_damping=1e-2)
        pos_goal, ang_goal = tolerance.position / 4, tolerance.angle / 4
        best: IkResult | None = None
        iterations = 0
        # Nearest yaw first; for each yaw the start, then the fixed seeds (local minima at joint
        # limits are the usual failure), within an attempt cap and an iteration budget.
        attempts = list(enumerate((yaw, seed) for yaw in yaw_candidates(target, current, free_yaw)
                                  for seed in [start, *self.seeds]))
        attempts = attempts[:1] if local else attempts
        # With a checker to judge, each attempt first runs without mink's collision limit (a
        # velocity damper: slower, and it can hold the hand short of a target near an obstacle),
        # then with it if the plain answer collides or falls short.
        plain = limits[:2]
        tries = [(k, y, s, use) for k, (y, s) in attempts for use in ((plain, limits) if checker is not None else (limits,))]
        # A turn whose hand pose itself collides (the palm on a shelf under a low button) is
        # dropped with its other seeds and collision-limited try: they only move the arm behind
        # the hand; the cap counts the attempts made, so the next turns get theirs.
        dead: set[float] = set()
        made: set[int] = set()
        for k, yaw, seed, use in tries:
            if best is not None and iterations > self.budget_iterations:
                break
            if yaw in dead:
                continue
            made.add(k)
            if len(made) > self.max_attempts:
                break
            goal = compose(target, rot_z(yaw))
            goal_mat = rotation_of(goal).as_matrix()
            frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(goal.quaternion)), np.asarray(goal.position)))
            qs = q0.copy()
            qs[self.qadr] = seed
            conf.update(qs)
            last = np.inf
            for k in range(self.max_iterations):
                iterations += 1
                try:
                    v = mink.solve_ik(conf, [frame, posture], 1.0, SOLVER, damping=1e-3, limits=use)
                except mink.NoSolutionFound:
                    break
                conf.integrate_inplace(v, 1.0)
                dp, da = _fast_error(conf, site, goal.position, goal_mat)
                if dp <= pos_goal * 0.25 and da <= ang_goal * 0.25:
                    break
                err = dp + 0.1 * da
                if k >= 10 and err > 0.98 * last:  # stalled: a local minimum, try the next seed
                    break
                last = min(last, err)
            q = conf.q[self.qadr].copy()
            dp, da = pose_error(_site_pose(conf, site), goal)
            if dp <= pos_goal and da <= ang_goal:
                if checker is None or checker.valid(q):
                    return IkResult(Reason.SUCCESS, q, dp, da, goal, iterations, (time.perf_counter() - t0) * 1e3)
                if checker.site_bound(q, site):
                    dead.add(yaw)
                contacts = checker.contacts(q)
                cand = IkResult(Reason.COLLISION, None, dp, da, goal, iterations, 0.0, f"solution in collision: {contacts[0] if contacts else '?'}")
            else:
                cand = IkResult(
                    Reason.NO_IK, None, dp, da, goal, iterations, 0.0,
                    f"{site} stays {dp * 1000:.1f} mm / {np.rad2deg(da):.1f} deg from the target "
                    f"(allowed {pos_goal * 1000:.1f} mm / {np.rad2deg(ang_goal):.2f} deg)",
                )
            if best is None or (cand.reason is Reason.COLLISION and best.reason is Reason.NO_IK) or (
                cand.reason is best.reason and cand.position_error < best.position_error
            ):
                best = cand
        assert best is not None
        ms = (time.perf_counter() - t0) * 1e3
        return IkResult(best.reason, None, best.position_error, best.angle_error, best.target, iterations, ms, best.detail)


def _fast_error(conf: mink.Configuration, site: str, pos: np.ndarray, mat: np.ndarray) -> tuple[float, float]:
    """Position and angle error of a site without building rotation objects (inner loop)."""
    d = conf.data
    sid = conf.model.site(site).id
    dp = float(np.linalg.norm(d.site_xpos[sid] - pos))
    cos = (float(np.sum(mat * d.site_xmat[sid].reshape(3, 3))) - 1.0) / 2.0
    return dp, float(np.arccos(np.clip(cos, -1.0, 1.0)))


def _site_pose(conf: mink.Configuration, site: str) -> Pose:
    d = conf.data
    sid = conf.model.site(site).id
    return Pose(d.site_xpos[sid].copy(), _mat_to_quat(d.site_xmat[sid]))


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, dtype=float).reshape(9))
    return q

