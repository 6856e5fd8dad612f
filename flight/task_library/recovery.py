"""What a careful person tries before asking for help: retry once, press harder, then feel around.

:class:`RecoverWatcher` is the paper's verification pattern with one more rung: after the
check has failed and the step was retried, it starts a recovery (here a tactile search) before
it raises a help request. :class:`TactileSearch` first presses the estimated button harder (a
stiff buckle), then re-presses around it on a widening ring in the template's own frame, by
moving the robot's own template offset, as hard as the escalation found safe but never softer
than its first rung (a stiff buckle under a misplaced marker: the estimate's press met the
housing, which says nothing of the button), and watches whether the restraint let go; it is
bounded in probes and time, and every press is bounded in force by the template's wrench range (the executor
enforces it): a harder press that meets more than that ends the escalation."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from flight.control.executor import Execution
from flight.control.outcome import Reason
from flight.planning.motion import MAX_PUSH_DEEPER
from flight.task_library.affordance import plan_first
from flight.task_library.memory import memory_of
from flight.task_library.sightings import Sightings
from flight.taskforce import ElementEvent, Param, Task, register_task
from flight.taskforce.watchers import _COMMON, RetryWatcher

__all__ = ["RecoverWatcher", "TactileSearch", "probe_offsets"]


@register_task("recover_watcher")
class RecoverWatcher(RetryWatcher):
    """On a failed check: retry the step ``max_retries`` times, then emit ``recover`` once,
    and ask the operator only if the check still fails after the recovery."""

    events = ("retry", "recover", "adjust")
    what = "checks"
    params = (Param("max_retries", int, 1, (0, 100)), *_COMMON)

    def limit(self) -> int:
        return self.p["max_retries"] + 2

    def correction_for(self, failures: int) -> str:
        return "retry" if failures <= self.p["max_retries"] else "recover"


def probe_offsets(spacing: float, rings: int) -> list[tuple[float, float]]:
    """(lateral, vertical) probe offsets on rings of 4, 8, 12... points, nearest ring first,
    each ring starting straight up and going round, so no direction is favoured."""
    probes: list[tuple[float, float]] = []
    for ring in range(1, rings + 1):
        n = 4 * ring
        for k in range(n):
            a = 2 * np.pi * k / n
            probes.append((round(ring * spacing * np.sin(a), 4), round(ring * spacing * np.cos(a), 4)))
    return probes


@register_task("tactile_search")
class TactileSearch(Task):
    """Presses again at small offsets around the estimate until the object is seen to move."""

    outcomes = ("done", "failed")
    params = (
        Param("object", str, "restraint"),
        Param("waypoint_set", str, "press_button"),
        Param("step", str, required=True, doc="the step whose estimate is the search's centre"),
        Param("spacing_m", float, 0.01, (0.002, 0.05)),
        Param("rings", int, 2, (1, 5)),
        Param("max_probes", int, 12, (1, 60)),
        Param("time_budget_s", float, 120.0, (1.0, 1800.0)),
        Param("min_move_m", float, 0.05, (0.001, 1.0)),
        Param("observe_s", float, 2.0, (0.2, 30.0)),
        Param("deeper_m", list, [], doc="first, presses on the estimate aimed this much deeper each (m, rising): "
              "on the soft arm, harder; a press stopped for its force ends them, and the rings press as "
              "deep as the deepest that was not, and at least as deep as the first"),
        Param("alternates", list, [], doc="waypoint sets probing the same way from elsewhere, planned in turn "
              "where the set cannot be"),
    )
    repeat_safe = False  # it moves the arm and its template offset

    def setup(self) -> None:
        self._seen = Sightings(self.services.bus, self.p["object"])

    def on_start(self, event: ElementEvent) -> str | None:
        s = self.services
        ref = memory_of(self).estimates(self.p["step"]).get(self.p["object"])
        if ref is None or self.p["object"] not in s.scene:
            self.finish("failed", reason="no_reference", detail=f"nothing to search around for {self.p['object']}")
            return None
        self._ref = np.asarray(ref.position, dtype=float)
        self._frame = Rotation.from_quat(np.roll(np.asarray(ref.quaternion, dtype=float), -1))
        base = s.scene.offset(self.p["object"])
        self._base_t, self._base_rpy = base.translation.copy(), base.rpy_deg.copy()
        deeper = self.p["deeper_m"]
        if not all(isinstance(d, (int, float)) and 0.0 < d <= MAX_PUSH_DEEPER for d in deeper) or deeper != sorted(deeper):
            self.finish("failed", reason="bad_params",
                        detail=f"deeper_m must rise within (0, {MAX_PUSH_DEEPER}] m, got {deeper!r}")
            return None
        harder: list[tuple[float, float, float | None]] = [(0.0, 0.0, float(d)) for d in deeper]
        ring: list[tuple[float, float, float | None]] = [
            (lat, vert, None) for lat, vert in probe_offsets(self.p["spacing_m"], self.p["rings"])]
        self._probes = (harder + ring)[: self.p["max_probes"]]
        # the deepest harder press that stayed within the force range; at least the first rung: a
        # press at a misplaced estimate may meet the housing, which says nothing of the button
        self._ring_deeper = float(deeper[0]) if deeper else 0.0
        self._tried: list[dict[str, float | str]] = []
        self._deadline = self.now + self.p["time_budget_s"]
        self._run: Execution | None = None
        self._backing_out = False
        self._observe_from = 0.0
        self._next()
        return None

    def _shift(self, lateral: float, vertical: float) -> np.ndarray:
        return self._base_t + self._frame.apply([0.0, lateral, vertical])

    def _next(self) -> None:
        """Plan the next probe (skipping probes that cannot be planned) or give up."""
        s = self.services
        while self._probes and self.now < self._deadline:
            if self.p["object"] not in s.scene:
                # perception took the template out (its marker unseen for a while): there is
                # nothing left to search around
                self._run = None
                self.finish("failed", reason="no_template",
                            detail=f"the {self.p['object']}'s template left the scene (its marker not seen) "
                                   f"after {len(self._tried)} probes", tried_probes=self._tried[-12:])
                return
            lateral, vertical, harder = self._probes.pop(0)
            deeper = self._ring_deeper if harder is None else harder
            s.scene.set_offset(self.p["object"], self._shift(lateral, vertical), self._base_rpy)
            plan = plan_first(s.planner, self.p["object"], [self.p["waypoint_set"], *self.p["alternates"]],
                              s.robot.joint_state(), stamp=self.now, push_deeper=deeper)
            self._probe = {"lateral_m": lateral, "vertical_m": vertical, **({"deeper_m": deeper} if deeper else {})}
            self._harder = harder is not None
            if plan.ok:
                self._run = Execution(s.robot, s.planner.kin, plan, s.clock)
                return
            self._tried.append({**self._probe, "result": plan.outcome.reason.value})
        self._give_up()

    def _restore_offset(self) -> None:
        """The template's offset as the search found it (if perception has not taken it out)."""
        if self.p["object"] in self.services.scene:
            self.services.scene.set_offset(self.p["object"], self._base_t, self._base_rpy)

    def _fail_on_fault(self, detail: str) -> None:
        self._restore_offset()
        self.finish("failed", reason="fault", detail=detail)

    def _give_up(self) -> None:
        self._restore_offset()
        self._run = None
        self.finish("failed", reason="search_exhausted",
                    detail=f"{len(self._tried)} probes around the estimate; the {self.p['object']} did not move",
                    tried_probes=self._tried[-12:],
                    estimates={self.p["object"]: {"position": [round(float(v), 4) for v in self._ref]}})

    def update(self) -> str | None:
        s = self.services
        if self._backing_out:
            if s.robot.trajectory_status().active:
                return None
            self._backing_out = False
            self._observe_from = self.now
            fault = s.robot.fault_state()
            if fault.estop or fault.faults:
                self._fail_on_fault(f"robot fault while backing out: {', '.join(fault.faults) or 'e-stop'}")
                return None
        if self._run is not None:
            outcome = self._run.step()
            if outcome is None:
                return None
            run, self._run = self._run, None
            if outcome.reason.value == "fault":
                self._fail_on_fault(outcome.detail)
                return None
            self._probe["result"] = outcome.reason.value
            if self._harder and outcome.reason is Reason.UNEXPECTED_FORCE:
                # more than the template allows (or nothing solid there): no harder press
                self._probes = [p for p in self._probes if p[2] is None]
            elif self._harder and outcome.ok:
                self._ring_deeper = max(self._ring_deeper, float(self._probe["deeper_m"]))
            self._observe_from = self.now
            # a press cut short (too much force, too little) may leave the finger on the housing,
            # and no next probe can start there: back out along the line it came first
            back = None if outcome.ok or run.segment is None else run.back_out(s.planner.limits(run.segment.waypoint.side))
            if back is not None:
                s.robot.start_trajectory(back)
                self._backing_out = True
            return None
        moved = self._seen.move(self._observe_from + 0.5, self._ref)
        gone = (self._seen.vanished(self._observe_from + 0.5)
                and self._seen.steady_before(memory_of(self).reference_began(self.p["step"])))
        if (moved is not None and moved >= self.p["min_move_m"]) or gone:
            self._tried.append({**self._probe, "result": "released"})
            self.services.count("recoveries_tactile")
            self.finish("done", probe=self._probe, probes=len(self._tried))
            return None
        if self.now - self._observe_from < self.p["observe_s"]:
            return None
        self._tried.append(self._probe)
        self._next()
        return None
