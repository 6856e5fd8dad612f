"""Execution of a plan through the robot interface, watched and ended with an outcome.

An :class:`Execution` is ticked: ``step()`` looks at the robot once (never blocks) and returns
the :class:`Outcome` when the execution has ended, so a TaskForce Task can tick it between other
work; ``step(dt)`` also advances the robot by ``dt`` first, and :func:`run` loops that to the end.

Per segment (one waypoint): command the waypoint's hand preset at the waypoint's grip effort
(and let it settle), start the trajectory from where the arm really is, and watch: faults
(``fault``), the controller's tracking error (``tracking_error``), wrist force above the
waypoint's range (``unexpected_force`` on contact motions, ``collision`` on free ones, where the
joint-effort residual against RNEA also counts), time (``timeout``). At the motion's end the hand
must be within the waypoint's tolerance by the robot's own FK (``tracking_error``), except on a
push (``force_min`` > 0), judged by force; then the ``on_arrival`` preset (same effort), then the
peak force at least ``force_min`` and the touch pads at least ``touch.min`` (``unexpected_force``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from flight.control.checks import effort_residual, force_magnitude, reach_error, touch_total
from flight.affordance.template import Waypoint
from flight.control.outcome import Outcome, Reason
from flight.planning.kinematics import Kinematics
from flight.planning.motion import Plan, Segment
from flight.planning.trajectory import JointLimits, sample, time_parameterize
from flight.robot.interface import HandPreset, JointState, JointTrajectory, RobotInterface
from shared.clock import Clock

__all__ = ["ExecutorConfig", "Execution", "run"]


@dataclass(frozen=True)
class ExecutorConfig:
    hand_settle_s: float = 1.2  # wait after a preset change (the fingers close in about a second)
    free_force_max: float = 15.0  # N at the wrist on free motions without an explicit range
    # N while an on_arrival preset closes the hand: the fingers squeezing what they wrap load the
    # wrist too (a power grasp of the CTB's bar reads ~50 N), so the approach's own range would
    # trip on a good grasp; the touch pads then judge the grasp.
    grip_force_max: float = 90.0
    force_debounce_s: float = 0.05  # a force must stay out of range this long to count
    tracking_max: float = 0.1  # rad, free motions
    contact_tracking_max: float = 0.3  # rad, approach/pull/retreat (contact slows the arm)
    effort_residual_max: float = 40.0  # N m over the RNEA expectation (gravity included), free motions
    # of the arm's nominal joint stiffness on contact motions (approach, pull, retreat): a soft
    # arm meets the object like a spring, so a misplaced hand presses, not crushes
    contact_stiffness: float = 0.5
    start_tolerance: float = 0.05  # rad: the arm must be this close to a segment's start
    # rad, after a push: the soft arm stands deflected by what it pushed (a stiff button, the
    # wrist turned for a low one), and the next line (the retreat) starts from there
    after_push_start_tolerance: float = 0.15
    timeout_factor: float = 2.0
    timeout_margin_s: float = 3.0


class Execution:
    """One plan being executed. Create it, then tick :meth:`step` until it returns an outcome."""

    def __init__(
        self,
        robot: RobotInterface,
        kinematics: Kinematics,
        plan: Plan,
        clock: Clock,
        config: ExecutorConfig = ExecutorConfig(),
        on_outcome: Callable[[Outcome], None] | None = None,
    ) -> None:
        self.robot = robot
        self.kin = kinematics
        self.plan = plan
        self.clock = clock
        self.config = config
        self.on_outcome = on_outcome
        self.outcome: Outcome | None = None
        self.figures: dict[str, list[float]] = {"reach_mm": [], "reach_deg": [], "peak_force_n": []}
        self._k = -1  # segment index
        self._phase = "next"
        self._until = 0.0
        self._preset: tuple[HandPreset, float] | None = None  # last commanded (preset, effort)
        self._over_since: float | None = None
        self._peak = 0.0
        self._t_start = 0.0
        if not plan.ok:
            self._finish(Reason(plan.outcome.reason), f"plan failed: {plan.outcome.detail}")

    # -- public -------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def segment(self) -> Segment | None:
        return self.plan.segments[self._k] if 0 <= self._k < len(self.plan.segments) else None

    def abort(self, reason: Reason, detail: str) -> Outcome:
        """End it now (an operator stop, a watcher's time limit): the arm holds where it is."""
        if self.outcome is None:
            self.robot.stop()
            self._finish(reason, detail)
        assert self.outcome is not None
        return self.outcome

    def back_out(self, limits: JointLimits) -> JointTrajectory | None:
        """The executed part of the current Cartesian segment (or of the one before, when the
        current one is a retreat or stopped at its start), reversed from the arm's joints now to
        that segment's start (collision-checked when it was planned): a contact motion cut short
        (a press that felt too little or too much, a pause, a retreat stopped by the force the
        press left) may leave the hand touching the object, and no plan may start there. A free
        motion cut short (it met something on the way) is backed out the same way: stopped
        there, the arm may stand against what it met and between the cameras and the object's
        markers, so the re-plan would find no template. None when there is nothing to undo or
        the hand is closed (it would drag what it holds). A hand this segment closed on arrival (a
        grasp whose touch fell short: the hook may hold the bar all the same) first opens to the
        shape it came in, the arm held still ``hand_settle_s`` meanwhile."""
        state = self.robot.joint_state()
        current = self.segment
        if current is not None and current.waypoint.cartesian and self._preset is not None \
                and self._preset[0] is not current.waypoint.hand and current.waypoint.hand is not HandPreset.POWER:
            back = self._reversed(current, state, limits)
            if back is None:
                return None
            self._set_hand(current, current.waypoint.hand)
            return _after_dwell(back, self.config.hand_settle_s)
        before = self.plan.segments[self._k - 1] if self._k > 0 else None
        # a segment stopped at its start leaves the hand where the one before it ended (on the
        # button): that one is undone instead; so is the push a retreat leaves (reversed, a
        # retreat leads back into the contact)
        if current is not None and not current.waypoint.cartesian:
            return self._reversed(current, state, limits) if current.waypoint.hand is not HandPreset.POWER else None
        for seg in ((before,) if current is not None and current.waypoint.motion == "retreat" else (current, before)):
            if seg is None or not seg.waypoint.cartesian or seg.waypoint.hand is HandPreset.POWER:
                return None
            back = self._reversed(seg, state, limits)
            if back is not None:
                return back
        return None

    @staticmethod
    def _reversed(seg: Segment, state: JointState, limits: JointLimits) -> JointTrajectory | None:
        """The part of ``seg``'s path the arm has travelled, from where it is back to the start
        (None when it has not left the start)."""
        traj = seg.trajectory
        q = np.array([state.get(n) for n in traj.joint_names])
        k = int(np.argmin(np.linalg.norm(traj.positions - q, axis=1)))
        return time_parameterize(traj.joint_names, np.vstack([q, traj.positions[k::-1]]), limits) if k > 0 else None

    def step(self, dt: float | None = None) -> Outcome | None:
        """Advance the robot by ``dt`` (if given), then look once; the outcome when done."""
        if self.outcome is not None:
            return self.outcome
        if dt:
            self.robot.advance(dt)
        now = self.clock.now()
        fault = self.robot.fault_state()
        if fault.estop or fault.faults:
            self.robot.stop()
            return self._finish(Reason.FAULT, f"robot fault: {', '.join(fault.faults) or 'e-stop'}")
        if self._phase == "next":
            return self._next_segment(now)
        seg = self.segment
        assert seg is not None
        if self._phase == "hand":
            if now >= self._until:
                return self._start_motion(seg, now)
            return None
        if self._phase == "move":
            return self._watch_motion(seg, now)
        if self._phase == "arrive":
            if self._force_exceeded(seg, now):
                return self.outcome
            if now >= self._until:
                return self._check_arrival(seg)
        return None

    # -- phases -------------------------------------------------------------------------
    def _next_segment(self, now: float) -> Outcome | None:
        self._k += 1
        if self._k >= len(self.plan.segments):
            return self._finish(Reason.SUCCESS, f"{len(self.plan.segments)} waypoints reached")
        seg = self.plan.segments[self._k]
        self._peak, self._over_since = 0.0, None
        if self._preset != (seg.waypoint.hand, seg.waypoint.effort):
            self._set_hand(seg, seg.waypoint.hand)
            self._phase, self._until = "hand", now + self.config.hand_settle_s
            return None
        return self._start_motion(seg, now)

    def _start_motion(self, seg: Segment, now: float) -> Outcome | None:
        traj = seg.trajectory
        state = self.robot.joint_state()
        q = np.array([state.position[state.names.index(n)] for n in traj.joint_names])
        gap = float(np.max(np.abs(q - traj.positions[0])))
        if gap > self._start_tolerance():
            return self._finish(
                Reason.TRACKING_ERROR, f"{seg.waypoint.name}: the arm is {gap:.3f} rad from the plan's start; replan"
            )
        positions = traj.positions.copy()
        positions[0] = q  # start exactly where the arm is (the gap is small)
        self._traj = JointTrajectory(traj.joint_names, traj.times, positions)
        stiffness = self.config.contact_stiffness if seg.waypoint.compliant else 1.0
        self.robot.set_arm_stiffness(seg.waypoint.side, stiffness)
        self.robot.start_trajectory(self._traj)
        self._phase, self._t_start = "move", now
        return None

    def _push_before(self) -> Waypoint | None:
        """The waypoint before the current one, if it was a push (it expected a minimum force)."""
        before = self.plan.segments[self._k - 1].waypoint if self._k > 0 else None
        return before if before is not None and before.wrench is not None and before.wrench.force_min > 0 else None

    def _start_tolerance(self) -> float:
        return self.config.after_push_start_tolerance if self._push_before() is not None else self.config.start_tolerance

    def _watch_motion(self, seg: Segment, now: float) -> Outcome | None:
        cfg = self.config
        wp = seg.waypoint
        status = self.robot.trajectory_status()
        if status.aborted_reason:
            reason = Reason.TRACKING_ERROR if "tracking" in status.aborted_reason else Reason.FAULT
            return self._finish(reason, f"{wp.name}: controller stopped the motion ({status.aborted_reason})")
        limit = cfg.contact_tracking_max if wp.cartesian else cfg.tracking_max
        if status.tracking_error > limit:
            self.robot.stop()
            return self._finish(
                Reason.TRACKING_ERROR, f"{wp.name}: tracking error {status.tracking_error:.3f} > {limit:.3f}",
                tracking_error=status.tracking_error,
            )
        if self._force_exceeded(seg, now):
            return self.outcome
        if not wp.cartesian:
            t = now - self._t_start
            _, v0 = sample(self._traj, t - 0.01)
            _, v1 = sample(self._traj, t + 0.01)
            residual = effort_residual(self.kin, self.robot.joint_state(), self._traj.joint_names, (v1 - v0) / 0.02)
            if float(np.max(residual)) > cfg.effort_residual_max:
                self.robot.stop()
                return self._finish(
                    Reason.COLLISION, f"{wp.name}: joint effort {float(np.max(residual)):.1f} N m above the expected",
                    effort_residual=float(np.max(residual)),
                )
        duration = float(self._traj.times[-1])
        if now - self._t_start > duration * cfg.timeout_factor + cfg.timeout_margin_s:
            self.robot.stop()
            return self._finish(Reason.TIMEOUT, f"{wp.name}: not done {now - self._t_start:.1f} s after a {duration:.1f} s motion")
        if not status.active and status.progress >= 1.0:
            err = reach_error(self.kin, self.robot.joint_state(), wp.site, seg.target)
            self.figures["reach_mm"].append(err.position * 1e3)
            self.figures["reach_deg"].append(float(np.rad2deg(err.angle)))
            # A push (a waypoint expecting a minimum force) aims past the surface on purpose and
            # may move what it pushes: its check is the force, not the position.
            push = wp.wrench is not None and wp.wrench.force_min > 0
            if not push and not err.within(wp.tolerance.position, wp.tolerance.angle):
                return self._finish(
                    Reason.TRACKING_ERROR,
                    f"{wp.name}: hand {err.position * 1e3:.1f} mm / {np.rad2deg(err.angle):.1f} deg from the waypoint",
                )
            if wp.on_arrival is not None and (wp.on_arrival, wp.effort) != self._preset:
                self._set_hand(seg, wp.on_arrival)
                self._phase, self._until = "arrive", now + cfg.hand_settle_s
                return None
            return self._check_arrival(seg)
        return None

    def _set_hand(self, seg: Segment, preset: HandPreset) -> None:
        self.robot.set_hand(seg.waypoint.side, preset, seg.waypoint.effort)
        self._preset = (preset, seg.waypoint.effort)

    def _force_exceeded(self, seg: Segment, now: float) -> bool:
        wp = seg.waypoint
        force = force_magnitude(self.robot.wrist_wrench(wp.side))
        self._peak = max(self._peak, force)
        limit = wp.wrench.force_max if wp.wrench is not None else self.config.free_force_max
        if self._phase == "arrive":
            limit = max(limit, self.config.grip_force_max)
        push = self._push_before()
        if wp.motion == "retreat" and push is not None and push.wrench is not None:
            limit = max(limit, push.wrench.force_max)  # it leaves loaded with what the push pressed
        if force <= limit:
            self._over_since = None
            return False
        self._over_since = now if self._over_since is None else self._over_since
        if now - self._over_since < self.config.force_debounce_s:
            return False
        self.robot.stop()
        reason = Reason.UNEXPECTED_FORCE if wp.cartesian else Reason.COLLISION
        self._finish(reason, f"{wp.name}: wrist force {force:.1f} N above {limit:.1f} N", force_n=force)
        return True

    def _check_arrival(self, seg: Segment) -> Outcome | None:
        wp = seg.waypoint
        self.figures["peak_force_n"].append(self._peak)
        if wp.wrench is not None and self._peak < wp.wrench.force_min:
            return self._finish(
                Reason.UNEXPECTED_FORCE, f"{wp.name}: peak wrist force {self._peak:.1f} N below the expected {wp.wrench.force_min:.1f} N"
            )
        if wp.touch is not None:
            felt = touch_total(self.robot.touch(wp.side), wp.touch.pads)
            if felt < wp.touch.min:
                return self._finish(
                    Reason.UNEXPECTED_FORCE, f"{wp.name}: touch {felt:.2f} N on {list(wp.touch.pads)} below {wp.touch.min:.2f} N"
                )
        self._phase = "next"
        return None

    def _finish(self, reason: Reason, detail: str, **figures: float) -> Outcome:
        seg = self.segment
        if seg is not None and not self.robot.fault_state().estop:
            self.robot.set_arm_stiffness(seg.waypoint.side, 1.0)  # what comes next is not this contact
        self.outcome = Outcome(
            "execute",
            reason,
            detail,
            self.plan.object,
            self.plan.waypoint_set,
            seg.waypoint.name if seg is not None else None,
            self.clock.now(),
            {**{k: list(v) for k, v in self.figures.items()}, **figures},
        )
        if self.on_outcome is not None:
            self.on_outcome(self.outcome)
        return self.outcome


def _after_dwell(traj: JointTrajectory, dwell_s: float) -> JointTrajectory:
    """``traj`` begun after holding its first point for ``dwell_s`` (a hand opening first)."""
    times = np.concatenate([[0.0], traj.times + dwell_s])
    return JointTrajectory(traj.joint_names, times, np.vstack([traj.positions[:1], traj.positions]))


def run(execution: Execution, *, step_s: float = 0.02, max_s: float = 600.0) -> Outcome:
    """Tick ``execution`` to its end, advancing the robot ``step_s`` at a time (tests, scripts)."""
    t0 = execution.clock.now()
    while True:
        outcome = execution.step(step_s)
        if outcome is not None:
            return outcome
        if execution.clock.now() - t0 > max_s:
            return execution.abort(Reason.TIMEOUT, f"execution still running after {max_s:.0f} s")
