"""Affordance Task steps: plan a template's waypoint set, execute the plan, check touch.

A step's plan goes from ``plan_step`` to ``execute_step`` through the engine's step memory
(:mod:`flight.task_library.memory`; events carry only small data). Each ends with the outcome reasons the Plan and Execute
watchers count (docs/contracts.md, "Outcomes")."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from flight.affordance.template import Tolerance
from flight.control.executor import Execution
from flight.planning.motion import ARM_JOINTS, Plan
from flight.planning.trajectory import JointLimits, time_parameterize
from flight.robot.interface import HandPreset, JointState, JointTrajectory, Pose
from flight.task_library.memory import ContactPath, memory_of
from flight.task_library.sightings import Sightings
from flight.taskforce import ElementEvent, Param, Task, register_task
from shared.states import ElementState

__all__ = ["MAX_HAND_LINE_M", "PlanStep", "PlanHandLine", "ExecuteStep", "VerifyTouch", "back_along", "on_contact_path",
           "plan_first", "pose_dict"]

MAX_HAND_LINE_M = 0.3  # a longer straight move of a loaded hand is a carry, not a lift

def pose_dict(pose: Pose) -> dict[str, list[float]]:
    """A pose as plain, short data for events, journals and help requests."""
    return {"position": [round(float(v), 4) for v in pose.position],
            "quaternion": [round(float(v), 4) for v in pose.quaternion]}


def plan_first(planner: Any, object: str, waypoint_sets: Sequence[str], state: JointState, **kw: Any) -> Plan:
    """The plan of the first of ``waypoint_sets`` that can be planned; if none can, the first's
    failure, its detail naming what the others met."""
    plans = []
    for name in waypoint_sets:
        plan = planner.plan_set(object, name, state, **kw)
        if plan.ok:
            return plan
        plans.append(plan)
    first = plans[0]
    if len(plans) > 1:
        others = "; ".join(f"{p.waypoint_set}: {p.outcome.detail}" for p in plans[1:])
        first.outcome = replace(first.outcome, detail=f"{first.outcome.detail} (also {others})")
    return first


def with_arm_at_plan_end(state: JointState, plan: Plan) -> JointState:
    """``state`` with ``plan``'s arm where the plan ends: another arm's plan is then checked
    against this arm where it will be, not where it is."""
    position = np.array(state.position, dtype=float)
    for name, value in zip(ARM_JOINTS[plan.side], plan.segments[-1].q_goal):
        position[state.names.index(name)] = value
    return replace(state, position=position)


def block_began(task: Task) -> float | None:
    """When the task's block started its current run (what the step memory's reference keys on)."""
    parent = task.parent
    return parent.start_event.t if parent is not None and parent.start_event is not None else None


@register_task("plan_step")
class PlanStep(Task):
    """Plans waypoints ``first..last`` of a template's waypoint set from the current joints."""

    outcomes = ("done", "failed")
    params = (
        Param("step", str, required=True, doc="name under which the plan is kept for execute_step"),
        Param("object", str, required=True),
        Param("waypoint_set", str, required=True),
        Param("first", int, 0, (0, 100)),
        Param("last", int, -1, (-1, 100), doc="-1: to the end of the set"),
        Param("wait_s", float, 5.0, (0.0, 120.0), doc="how long to wait for the object's template"),
        Param("alternates", list, [], doc="waypoint sets doing the same another way, planned in turn when "
              "the set cannot be (e.g. a press from above where the hand finds no room under it)"),
        Param("fresh_s", float, 0.0, (0.0, 30.0), doc="a re-plan in the same run of the step waits for a "
              "template sighted this long after it began (the failed contact may have moved the object: the "
              "filter's window must hold only new sightings); 0: plan with the template as it is"),
        Param("beside", str, "", doc="a step of the other arm, planned before and not yet executed: this "
              "arm's plan is checked against that arm where its plan ends (two hands on one handle)"),
    )

    def setup(self) -> None:
        self._seen = Sightings(self.services.bus, self.p["object"])

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        self._began = block_began(self)
        self._replan = memory_of(self).planned_since(self.p["step"], self._began)
        return None

    def update(self) -> str | None:
        s = self.services
        if self.p["object"] not in s.scene:
            # the template went stale while the robot was not looking: give perception a moment
            if self.now - self._since < self.p["wait_s"]:
                return None
            self.finish("failed", reason="no_plan", detail=f"no template for {self.p['object']} in the scene")
            return None
        if self._replan and self.p["fresh_s"] > 0:
            # a still object's template keeps the stamp of its last move: seen is perception's
            # newest pose of it, or the operator's placement
            seen = max(self._seen.newest, s.scene.get(self.p["object"]).stamp)
            if seen < self._since + self.p["fresh_s"]:
                if self.now - self._since < self.p["wait_s"] + self.p["fresh_s"]:
                    return None
                self.finish("failed", reason="no_plan", detail=f"no sighting of {self.p['object']} since the step's "
                            f"last motion ({self.now - seen:.1f} s old): not planning on where it was")
                return None
        last = None if self.p["last"] < 0 else self.p["last"]
        estimates = {name: inst.pose for name, inst in s.scene.instances().items()}
        state = s.robot.joint_state()
        if self.p["beside"]:
            other = memory_of(self).plan(self.p["beside"])
            if other is None or not other.ok or other.side is None:
                self.finish("failed", reason="no_plan", detail=f"no plan of step {self.p['beside']!r} to plan beside")
                return None
            state = with_arm_at_plan_end(state, other)
        plan = plan_first(s.planner, self.p["object"], [self.p["waypoint_set"], *self.p["alternates"]],
                          state, first=self.p["first"], last=last, stamp=self.now)
        began = self._began
        memory_of(self).planned(self.p["step"], plan, estimates, began)
        if s.recorder is not None and plan.ok:
            s.recorder.plan(self.p["step"], plan, s.planner.kin, s.robot.joint_state())
        used = {self.p["object"]: pose_dict(estimates[self.p["object"]])}
        if plan.ok:
            self.finish("done", segments=len(plan.segments))
        else:
            self.finish("failed", reason=plan.outcome.reason.value, detail=plan.outcome.detail,
                        waypoint=plan.outcome.waypoint, estimates=used)
        return None


@register_task("plan_hand_line")
class PlanHandLine(Task):
    """Plans a straight line of a closed hand by ``offset`` (odom) from where it was when the
    step first planned in its block's run, for ``execute_step``: lifting what it holds (a bag's
    front off the shelf before its back leaves the ledge), where a template's waypoints do not
    apply as the object moves with the hand. A re-plan (the loaded arm stopped short) goes to
    the same end, never ``offset`` further (after a restart of the flight process the end is
    taken afresh from where the hand is). ``hand`` is held on the way (open: a hand that has let
    go and leaves, or slides its hook off a bar)."""

    outcomes = ("done", "failed")
    params = (
        Param("step", str, required=True, doc="name under which the plan is kept for execute_step"),
        Param("side", str, "right", choices=("right", "left")),
        Param("offset", list, required=True, length=3, range=(-MAX_HAND_LINE_M, MAX_HAND_LINE_M),
              doc="[dx, dy, dz] m in odom"),
        Param("holding", str, required=True, doc="the object in the hand (its template may be touched)"),
        Param("force_max", float, 150.0, (1.0, 400.0), doc="N at the wrist: the held weight and more stops it"),
        Param("tolerance_m", float, 0.03, (0.001, 0.2), doc="how near the line's end the loaded arm must come"),
        Param("tolerance_deg", float, 6.0, (0.1, 30.0), doc="and how little turned from its start orientation"),
        Param("hand", str, HandPreset.POWER.value,
              choices=(HandPreset.POWER.value, HandPreset.OPEN.value, HandPreset.UNHOOK.value)),
    )

    def setup(self) -> None:
        self._goal: tuple[float | None, Pose] | None = None  # the line's end, per run of the block

    def update(self) -> str | None:
        s = self.services
        offset = self.p["offset"]
        if float(np.linalg.norm(offset)) > MAX_HAND_LINE_M:
            self.finish("failed", reason="bad_params", detail=f"offset must be [dx, dy, dz] within "
                        f"{MAX_HAND_LINE_M:g} m, got {offset!r}")
            return None
        memory, began = memory_of(self), block_began(self)
        if self._goal is None or self._goal[0] != began:
            start = s.planner.site_pose(self.p["side"], s.robot.joint_state())
            self._goal = (began, Pose(np.asarray(start.position, dtype=float) + np.asarray(offset, dtype=float),
                                      start.quaternion))
        plan = s.planner.plan_hand_line(self.p["side"], self._goal[1], s.robot.joint_state(), holding=self.p["holding"],
                                        force_max=self.p["force_max"], stamp=self.now, hand=HandPreset(self.p["hand"]),
                                        tolerance=Tolerance(self.p["tolerance_m"], np.deg2rad(self.p["tolerance_deg"])))
        estimates = {name: inst.pose for name, inst in s.scene.instances().items()}
        memory.planned(self.p["step"], plan, estimates, began)
        if plan.ok:
            self.finish("done", segments=len(plan.segments))
        else:
            self.finish("failed", reason=plan.outcome.reason.value, detail=plan.outcome.detail,
                        waypoint=plan.outcome.waypoint)
        return None


@register_task("execute_step")
class ExecuteStep(Task):
    """Executes the step's latest plan through the robot interface, watched by the executor."""

    outcomes = ("done", "failed")
    params = (Param("step", str, required=True),)
    repeat_safe = False  # its plan starts where the arm was: run twice it would start elsewhere
    _run: Execution | None = None  # none after a restart: the plan is gone
    _resumed: str | None = None  # after a restart: backing out of the contact motion it was in

    def on_start(self, event: ElementEvent) -> str | None:
        s = self.services
        plan = memory_of(self).plan(self.p["step"])
        self._failure: dict[str, Any] | None = None  # reported once the back-out has ended
        if plan is None:
            self.finish("failed", reason="no_plan", detail="no plan for this step (replan)")
            return None
        self._run = Execution(s.robot, s.planner.kin, plan, s.clock)
        return None

    def on_restore(self, event: ElementEvent) -> str | None:
        """The flight process stopped during this motion and started again: the arm stopped
        where it was (the robot's controller held it), and the plan is gone. What to do is read
        from the arm's joints and the hand's touch, against the plan's journaled contact paths:

        * the arm at the end of a grasp and the hand holding what the waypoint expects: the
          motion got there, so it is done (the step's check feels the grip again);
        * the arm part-way along a contact motion with the hand not holding: it backs out the
          way it came (no plan may start touching the object) and is done: the press may have
          let the strap go already, and the step's check looks (if not, its watcher redoes it);
        * anywhere else (a free motion; an e-stop latched; a closed hand not at its goal): it
          fails ``interrupted`` at once, and the step's watcher plans again from where the arm
          is, with what perception sees now."""
        s = self.services
        self._failure = None
        detail = "the flight process restarted during this motion; replanning from here"
        found = on_contact_path(memory_of(self).contact_paths(self.p["step"]), s.robot.joint_state())
        if found is None or s.robot.fault_state().estop:  # e-stopped: nothing may move until the reset
            self.finish("failed", reason="interrupted", detail=detail)
            return None
        path, k = found
        holding = _holding(s.robot.touch(path.side), path)
        if holding is not None and k == len(path.path) - 1:
            self.finish("done", resumed=f"{path.waypoint} reached before the restart", touch_n=round(holding, 2))
            return None
        if holding is not None or path.hand is HandPreset.POWER or k == 0:
            self.finish("failed", reason="interrupted", detail=detail)  # backing out would drag what it holds
            return None
        self._resumed = f"restarted on the way to {path.waypoint}"
        s.robot.start_trajectory(back_along(path, s.robot.joint_state(), k, s.planner.limits(path.side)))
        return None

    def update(self) -> str | None:
        if self._failure is not None:
            status = self.services.robot.trajectory_status()
            if status.active:
                return None
            how = f"backing out stopped ({status.aborted_reason})" if status.aborted_reason else "backed out along its path"
            self.finish("failed", **{**self._failure, "detail": f"{self._failure['detail']}; {how}"})
            return None
        if self._resumed is not None:
            status = self.services.robot.trajectory_status()
            if status.active:
                return None
            if status.aborted_reason:
                self.finish("failed", reason="interrupted",
                            detail=f"{self._resumed}; backing out stopped ({status.aborted_reason})")
            else:
                self.finish("done", resumed=f"{self._resumed}; backed out along its path, the check decides")
            return None
        assert self._run is not None
        outcome = self._run.step()
        if outcome is None:
            return None
        if outcome.ok:
            self.finish("done", **_figures(outcome.figures))
        else:
            self._fail(reason=outcome.reason.value, detail=outcome.detail, waypoint=outcome.waypoint,
                       **_figures(outcome.figures))
        return None

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        # the arm stopped part-way: this plan no longer starts where the arm is; replan
        self._fail(reason="interrupted", detail="paused mid-motion; replanning from here")

    def _fail(self, **payload: Any) -> None:
        """End failed, so the watcher replans. Stopped in a contact motion (a press that felt
        too little, a pause mid-press) the hand may still touch the object, and no plan may
        start there: it first backs out along the line it came, then reports."""
        s = self.services
        back, run = None, self._run
        if run is not None and not s.robot.fault_state().estop and run.segment is not None:
            back = run.back_out(s.planner.limits(run.segment.waypoint.side))
        if back is None:
            self.finish("failed", **payload)
            return
        self._failure = payload
        s.robot.start_trajectory(back)

    def on_terminate(self, state: ElementState) -> None:
        if state is not ElementState.SUCCEEDED:
            self.services.robot.stop()


ON_PATH_RAD = 0.15  # an arm this close (every joint) to a point of a contact path is on it


def on_contact_path(paths: list[ContactPath], state: JointState) -> tuple[ContactPath, int] | None:
    """The contact path the arm is on and the index of its nearest point, or None."""
    best: tuple[float, ContactPath, int] | None = None
    for path in paths:
        q = np.array([state.get(n) for n in path.joints])
        gaps = np.max(np.abs(path.path - q), axis=1)
        k = int(np.argmin(gaps))
        if gaps[k] <= ON_PATH_RAD and (best is None or gaps[k] < best[0]):
            best = (float(gaps[k]), path, k)
    return None if best is None else (best[1], best[2])


def back_along(path: ContactPath, state: JointState, k: int, limits: JointLimits) -> JointTrajectory:
    """The arm from where it is back along ``path``, from its point ``k`` to its start."""
    q = np.array([state.get(n) for n in path.joints])
    return time_parameterize(path.joints, np.vstack([q, path.path[k::-1]]), limits)


def _holding(touch: dict[str, float], path: ContactPath) -> float | None:
    """The grip the hand feels, if this path's waypoint closes it on arrival and its pads feel
    what the waypoint expects; else None."""
    if path.on_arrival is not HandPreset.POWER and path.hand is not HandPreset.POWER:
        return None
    felt = sum(float(touch.get(pad, 0.0)) for pad in path.touch_pads)
    return felt if path.touch_pads and felt >= path.touch_min else None


def _figures(figures: dict[str, Any]) -> dict[str, Any]:
    """The executor's measured figures, rounded, for the event payload."""
    out: dict[str, Any] = {}
    for key, value in figures.items():
        if isinstance(value, list):
            out[key] = [round(float(v), 2) for v in value][-8:]
        elif isinstance(value, (int, float)):
            out[key] = round(float(value), 3)
    return out


@register_task("verify_touch")
class VerifyTouch(Task):
    """Checks a grasp by touch: the summed normal force on the named pads of a hand."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=("right", "left")),
        Param("pads", list, ["palm", "index", "middle", "thumb"]),
        Param("min_n", float, 2.0, (0.0, 200.0)),
        Param("min_pads", int, 2, (1, 6), doc="how many pads must each feel at least 0.2 N"),
        Param("settle_s", float, 0.3, (0.0, 10.0)),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        return None

    def update(self) -> str | None:
        if self.now - self._since < self.p["settle_s"]:
            return None
        touch = self.services.robot.touch(self.p["side"])
        forces = {pad: float(touch.get(pad, 0.0)) for pad in self.p["pads"]}
        total = sum(forces.values())
        contact = sum(1 for f in forces.values() if f >= 0.2)
        if total >= self.p["min_n"] and contact >= self.p["min_pads"]:
            self.finish("done", touch_n=round(total, 2))
        else:
            self.finish("failed", reason="no_grasp",
                        detail=f"touch {total:.1f} N on {contact} pads (need {self.p['min_n']} N on {self.p['min_pads']})",
                        touch={k: round(v, 2) for k, v in forces.items()})
        return None
