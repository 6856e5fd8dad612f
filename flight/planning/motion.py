"""From a template instance's waypoint set to timed, checked arm trajectories.

For each waypoint: its target in odom is the instance pose (with the operator's offset) times
the waypoint's pose; ``free`` waypoints get IK (mink) then a joint-space plan (OMPL),
``approach``/``pull``/``retreat`` a straight Cartesian line. Every path is re-checked densely
with a safety margin and timed within the joint limits. Every call ends with an
:class:`Outcome`; failures are reasons, never exceptions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from flight.geometry import compose, rot_z
from flight.affordance.scene import PlanningScene
from flight.affordance.template import Tolerance, Waypoint, WrenchRange
from flight.control.outcome import Outcome, Reason
from flight.planning.cartesian import plan_line
from flight.planning.collision import CollisionChecker
from flight.planning.ik import IkSolver, yaw_candidates
from flight.planning.kinematics import Kinematics
from flight.planning.planner import JointSpacePlanner
from flight.planning.trajectory import JointLimits, time_parameterize
from flight.planning.world import PlanningWorld
from flight.robot.description import command_speeds
from flight.robot.interface import HandPreset, JointState, JointTrajectory, Pose, Side
from flight.robot.joints import PALM_SITES

__all__ = ["ARM_JOINTS", "MAX_PUSH_DEEPER", "PlannerConfig", "Segment", "Plan", "MotionPlanner", "HandPose"]

HandPose = Callable[[Side, HandPreset], dict[str, float]]
MAX_PUSH_DEEPER = 0.03  # m: a push aimed further past its waypoint is no longer the template's push

ARM_JOINTS: dict[str, tuple[str, ...]] = {
    side: tuple(f"{p}_{j}" for j in ("joint0", "joint1", "joint2", "joint3", "joint4", "wrist_pitch", "wrist_yaw"))
    for side, p in (("right", "r"), ("left", "l"))
}


@dataclass(frozen=True)
class PlannerConfig:
    planner: str = "RRTConnect"
    time_limit: float = 1.0  # s of OMPL search per free segment
    clearance: float = 0.01  # m, free motions and their goals
    cartesian_clearance: float = 0.003  # m, straight lines near the object
    recheck_clearance: float = 0.005  # m, dense re-check of free paths
    recheck_step: float = 0.005  # rad between re-checked configurations
    cartesian_step: float = 0.01  # m between IK solutions on a line
    cartesian_speed: float = 0.03  # m/s cap of the site's speed on lines (contact steps go slow)
    acceleration: float = 1.5  # rad/s^2 per arm joint (speeds: the robot description's)
    attempts: int = 2  # OMPL runs per free segment when a dense re-check fails


@dataclass(frozen=True)
class Segment:
    """One waypoint's motion: the trajectory of the arm's joints that reaches it."""

    object: str
    waypoint: Waypoint
    target: Pose  # site target in odom, after the yaw choice
    trajectory: JointTrajectory
    q_goal: np.ndarray
    exact: bool
    ik_ms: float
    plan_ms: float


@dataclass
class Plan:
    outcome: Outcome
    object: str
    waypoint_set: str
    side: Side | None
    segments: list[Segment] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.outcome.ok


class MotionPlanner:
    """Plans waypoint sets of the template instances in ``scene``."""

    def __init__(
        self,
        world: PlanningWorld,
        kinematics: Kinematics,
        config: PlannerConfig = PlannerConfig(),
        hand_pose: HandPose | None = None,
    ) -> None:
        self.world = world
        self.kin = kinematics
        self.config = config
        # The hand's joint values for a preset (the robot's preset table). With it each segment
        # is planned with the hand shaped as the waypoint commands, not as the encoders last
        # saw it (a finger bent by a push springs back); without it, the measured hand is used.
        self.hand_pose = hand_pose
        self.joint_planner = JointSpacePlanner(config.planner, time_limit=config.time_limit)
        self._ik: dict[Side, IkSolver] = {}

    @property
    def scene(self) -> PlanningScene:
        return self.world.scene

    def ik_solver(self, side: Side) -> IkSolver:
        if side not in self._ik:
            self._ik[side] = IkSolver(self.world, ARM_JOINTS[side])
        return self._ik[side]

    def limits(self, side: Side) -> JointLimits:
        """The arm's joint limits for timing: each joint's command speed from the robot
        description (what the controller lets it do), the configured acceleration."""
        group = ARM_JOINTS[side]
        return JointLimits(np.array(command_speeds(group)), np.full(len(group), self.config.acceleration))

    def targets(self, object: str, waypoint_set: str) -> list[Pose]:
        """The site targets (odom, before any yaw choice) the next plan of this set would use."""
        inst = self.scene.get(object)
        return [compose(inst.pose, w.pose) for w in inst.template.waypoint_set(waypoint_set).waypoints]

    def plan_set(
        self,
        object: str,
        waypoint_set: str,
        state: JointState,
        *,
        first: int = 0,
        last: int | None = None,
        stamp: float = 0.0,
        push_deeper: float = 0.0,
    ) -> Plan:
        """Plan waypoints ``first..last`` (inclusive) of a set, chaining each goal into the next
        start, from the robot's ``state``. ``push_deeper`` (m) aims the set's pushes (waypoints
        expecting a minimum force) that much further along the site's +z, the push axis: on a
        soft arm a deeper aim is a harder push (the executor still bounds it by the waypoint's
        force range)."""
        if not np.isfinite(push_deeper) or not 0.0 <= push_deeper <= MAX_PUSH_DEEPER:
            return Plan(Outcome("plan", Reason.NO_PLAN, f"push_deeper must be in [0, {MAX_PUSH_DEEPER}] m, got {push_deeper}",
                                object, waypoint_set, stamp=stamp), object, waypoint_set, None)
        self.world.sync()
        try:
            inst = self.scene.get(object)
            wset = inst.template.waypoint_set(waypoint_set)
        except KeyError as e:
            return Plan(Outcome("plan", Reason.NO_PLAN, str(e.args[0]), object, waypoint_set, stamp=stamp), object, waypoint_set, None)
        waypoints = wset.waypoints[first : (len(wset.waypoints) if last is None else last + 1)]
        side = wset.side
        group = ARM_JOINTS[side]
        self.world.set_state(state)
        q = np.array([state.position[state.names.index(n)] for n in group])
        plan = Plan(Outcome("plan", Reason.SUCCESS, "", object, waypoint_set, stamp=stamp), object, waypoint_set, side)
        figures: dict[str, list[float]] = {"ik_ms": [], "plan_ms": [], "exact": []}
        for wp in waypoints:
            target = compose(inst.pose, wp.pose)
            if push_deeper and wp.wrench is not None and wp.wrench.force_min > 0:
                target = compose(target, Pose(np.array([0.0, 0.0, push_deeper]), np.array([1.0, 0.0, 0.0, 0.0])))
            if self.hand_pose is not None:
                self.world.set_joints(self.hand_pose(side, wp.hand))
            seg = self._plan_waypoint(object, wp, target, group, q)
            if isinstance(seg, Outcome):
                plan.outcome = Outcome(
                    "plan", seg.reason, seg.detail, object, waypoint_set, wp.name, stamp, {**figures, **seg.figures}
                )
                return plan
            plan.segments.append(seg)
            figures["ik_ms"].append(seg.ik_ms)
            figures["plan_ms"].append(seg.plan_ms)
            figures["exact"].append(float(seg.exact))
            q = seg.q_goal
        plan.outcome = Outcome("plan", Reason.SUCCESS, f"{len(plan.segments)} segments", object, waypoint_set, None, stamp, figures)
        return plan

    def site_pose(self, side: Side, state: JointState, site: str | None = None) -> Pose:
        """Where the ``side`` arm's ``site`` (its palm by default) is (odom) at the joints of ``state``."""
        group = ARM_JOINTS[side]
        self.world.set_state(state)
        q = np.array([state.position[state.names.index(n)] for n in group])
        return self.kin.site_pose(self._full(group, q), PALM_SITES[side] if site is None else site)

    def plan_hand_line(
        self,
        side: Side,
        goal: Pose,
        state: JointState,
        *,
        holding: str,
        force_max: float,
        tolerance: Tolerance,
        stamp: float = 0.0,
        hand: HandPreset = HandPreset.POWER,
    ) -> Plan:
        """A straight line of the palm from where it is to ``goal`` (odom) with the hand closed on
        ``holding`` (what it may touch on the way): a lift of what it holds, where no template
        waypoint applies because the object moves with the hand. ``hand`` is the hand's preset
        on the way: open, the hand follows down what it has just let go."""
        wp = Waypoint("hand_line", PALM_SITES[side], Pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])),
                      hand, "lift", tolerance, wrench=WrenchRange(force_max=force_max))
        self.world.sync()
        group = ARM_JOINTS[side]
        self.world.set_state(state)
        q = np.array([state.position[state.names.index(n)] for n in group])
        if self.hand_pose is not None:
            self.world.set_joints(self.hand_pose(side, hand))
        seg = self._plan_waypoint(holding, wp, goal, group, q)
        if isinstance(seg, Outcome):
            return Plan(Outcome("plan", seg.reason, seg.detail, holding, "hand_line", wp.name, stamp, seg.figures),
                        holding, "hand_line", side)
        figures = {"ik_ms": [seg.ik_ms], "plan_ms": [seg.plan_ms], "exact": [float(seg.exact)]}
        return Plan(Outcome("plan", Reason.SUCCESS, "1 segments", holding, "hand_line", None, stamp, figures),
                    holding, "hand_line", side, [seg])

    # -- one waypoint -------------------------------------------------------------------
    def _fail(self, reason: Reason, wp: Waypoint, detail: str, **figures: float) -> Outcome:
        return Outcome("plan", reason, f"{wp.name}: {detail}", waypoint=wp.name, figures=dict(figures))

    def _plan_waypoint(self, object: str, wp: Waypoint, target: Pose, group: tuple[str, ...], q0: np.ndarray) -> Segment | Outcome:
        cfg = self.config
        t0 = time.perf_counter()
        ik = self.ik_solver(wp.side)
        lower, upper = self.world.joint_limits(group)
        allowed = (object,) if wp.cartesian else ()
        clearance = cfg.cartesian_clearance if wp.cartesian else cfg.clearance
        checker = CollisionChecker(self.world, group, clearance=clearance, allowed_objects=allowed)
        recheck = cfg.recheck_clearance
        if not checker.valid(q0):
            # The robot is where it is: a start closer than the clearance (but not touching)
            # lowers the clearance of this one segment to just under the start's distance.
            contacts = checker.contacts(q0)
            closest = min(c.distance for c in contacts)
            if closest <= 0.0005:
                return self._fail(Reason.COLLISION, wp, f"start in collision: {min(contacts, key=lambda c: c.distance)}")
            clearance = closest - 0.0005
            recheck = min(recheck, clearance)
            checker = CollisionChecker(self.world, group, clearance=clearance, allowed_objects=allowed)
        if wp.cartesian:
            start_pose = self.kin.site_pose(self._full(group, q0), wp.site)
            # Keep the hand's turn continuous on the line: the allowed yaw nearest the start.
            yaw = yaw_candidates(target, start_pose, wp.free_yaw)[0]
            goal = compose(target, rot_z(yaw))
            t_ik = time.perf_counter()
            line = plan_line(ik, checker, wp.site, q0, start_pose, goal, tolerance=wp.tolerance, allowed_objects=allowed, step=cfg.cartesian_step)
            if line.reason is not Reason.SUCCESS:
                return self._fail(line.reason, wp, line.detail, fraction=line.fraction)
            assert line.path is not None
            path, exact, ik_ms = line.path, True, (time.perf_counter() - t_ik) * 1e3 / max(1, len(line.path) - 1)
        else:
            res = ik.solve(wp.site, target, q0, tolerance=wp.tolerance, free_yaw=wp.free_yaw, checker=checker)
            ik_ms = res.ms
            if not res.ok:
                return self._fail(res.reason, wp, res.detail, ik_ms=res.ms)
            assert res.q is not None and res.target is not None
            goal = res.target
            found, bad = None, None
            for _ in range(max(1, cfg.attempts)):
                jp = self.joint_planner.plan(checker, lower, upper, q0, res.q)
                if not jp.exact or jp.path is None:
                    return self._fail(Reason.NO_PLAN, wp, f"no exact joint-space plan in {cfg.time_limit:.1f} s ({jp.status})")
                ok, bad = checker.check_path(jp.path, max_step=cfg.recheck_step, clearance=recheck)
                if ok:
                    found = jp
                    break
            if found is None:
                assert bad is not None
                contacts = checker.contacts(bad, recheck)
                return self._fail(Reason.COLLISION, wp, f"dense re-check: {contacts[0] if contacts else 'collision'}")
            path, exact = found.path, True
        if wp.cartesian:
            ok, bad = checker.check_path(path, max_step=cfg.recheck_step, clearance=0.0)
            if not ok:
                contacts = checker.contacts(bad, 0.0)
                return self._fail(Reason.COLLISION, wp, f"dense re-check: {contacts[0] if contacts else 'collision'}")
        traj = time_parameterize(group, path, self.limits(wp.side))
        if wp.cartesian:
            traj = self._cap_site_speed(traj, group, wp.site)
        plan_ms = (time.perf_counter() - t0) * 1e3
        return Segment(object, wp, goal, traj, path[-1].copy(), exact, ik_ms, plan_ms)

    # -- helpers ------------------------------------------------------------------------
    def _full(self, group: tuple[str, ...], q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration: the world's baseline (the robot's joints come first and in
        the same order, checked by Kinematics) with ``group`` set to ``q``."""
        full = self.world.qpos[: self.kin.model.nq].copy()
        full[self.world.joint_qadr(group)] = q
        return full

    def _cap_site_speed(self, traj: JointTrajectory, group: tuple[str, ...], site: str) -> JointTrajectory:
        """Stretch a line's timing so the site never moves faster than the Cartesian cap."""
        pts = [self.kin.site_pose(self._full(group, q), site).position for q in traj.positions]
        dx = np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1)
        dt = np.diff(traj.times)
        speed = float(np.max(dx / np.maximum(dt, 1e-9))) if len(dt) else 0.0
        s = max(1.0, speed / self.config.cartesian_speed)
        return JointTrajectory(traj.joint_names, traj.times * s, traj.positions)
