"""Perception Tasks of the mission: wait for templates, and check what an action did by looking.

They read only what the perception chain publishes (filtered object poses on the flight bus)
and the planning scene it fills: the robot's own senses, never the simulator's truth."""

from __future__ import annotations

from typing import Any

import numpy as np

from flight.geometry import rotation_of
from flight.task_library.affordance import pose_dict
from flight.task_library.memory import memory_of
from flight.task_library.sightings import Sightings
from flight.taskforce import ElementEvent, Param, PendingHelp, Task, register_task
from shared.operator_vocabulary import Action

__all__ = ["WaitForTemplates", "VerifyMoved"]


@register_task("wait_for_templates")
class WaitForTemplates(Task):
    """Done when every named object has a template in the planning scene; after ``timeout_s``
    it asks the operator: ``place`` (the operator put in the missing template) or ``retry``
    waits again."""

    outcomes = ("done", "failed")
    params = (
        Param("objects", list, required=True, doc="object names of the dictionary"),
        Param("timeout_s", float, 15.0, (0.1, 3600.0)),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        return None

    def update(self) -> str | None:
        scene = self.services.scene
        missing = [o for o in self.p["objects"] if o not in scene]
        if not missing:
            self.remember(estimates={o: pose_dict(scene.get(o).pose) for o in self.p["objects"]})
            return "done"
        if self.now - self._since > self.p["timeout_s"]:
            seen = scene.instances()  # their poses help the operator place the missing ones
            self.request_help(f"no template for {', '.join(missing)} after {self.p['timeout_s']:.0f} s",
                              context={"missing": missing, "seen": sorted(seen),
                                       "estimates": {o: pose_dict(i.pose) for o, i in sorted(seen.items())}},
                              responses=(Action.PLACE, Action.RETRY, Action.SKIP, Action.ABORT))
        return None


@register_task("verify_moved")
class VerifyMoved(Task):
    """Checks by looking that an object moved (e.g. the strap swung clear, the bag came out).

    The reference is the estimate the step first planned with since its block began
    (the step memory's reference: later replans, after an interrupted or partly done action, a
    restart of the flight process, do not move it); after
    ``settle_s`` (so the filter window holds only new samples) it compares the newest filtered
    pose. ``vanish_ok``: an object no longer seen while other markers still are counts as moved
    (a released strap swings out of view; a blind camera proves nothing), if it was seen
    steadily before its step began (an object seen in few frames then proves nothing by not
    being seen now; with no record of before, as in a restarted flight, the vanish counts). An object whose
    template the operator placed (perception never saw its marker) cannot be judged by the
    robot's looking, and the next step cannot tell either (a bag can be dragged out under a
    latched strap): the check asks the operator, who sees the snapshot. ``skip``: it moved, go
    on; ``retry``: it did not, the check fails and its watcher tries the step again."""

    outcomes = ("done", "failed")
    params = (
        Param("object", str, required=True),
        Param("step", str, required=True, doc="the step whose planning estimate is the reference"),
        Param("min_move_m", float, 0.05, (0.001, 2.0)),
        Param("axis", list, [], doc="optional vector: measure the move along it"),
        Param("axis_frame", str, "odom", doc="odom, or object: the axis is in the reference pose's frame "
                                             "([1, 0, 0]: out of the object's front face, wherever it faces)"),
        Param("settle_s", float, 1.5, (0.0, 60.0)),
        Param("observe_s", float, 4.0, (0.1, 120.0)),
        Param("vanish_ok", bool, False),
    )

    def setup(self) -> None:
        self._seen = Sightings(self.services.bus, self.p["object"])

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        ref = memory_of(self).reference(self.p["step"]).get(self.p["object"])
        if ref is None:
            self.finish("failed", reason="no_reference", detail=f"step {self.p['step']!r} left no estimate")
            return None
        self._ref = np.asarray(ref.position, dtype=float)
        axis = self.p["axis"]
        if self.p["axis_frame"] not in ("odom", "object"):
            self.finish("failed", reason="bad_params", detail=f"axis_frame must be odom or object, not {self.p['axis_frame']!r}")
            return None
        self._axis = list(rotation_of(ref).apply(axis)) if axis and self.p["axis_frame"] == "object" else axis
        return None

    def update(self) -> str | None:
        elapsed = self.now - self._since
        if elapsed < self.p["settle_s"]:
            return None
        fresh_after = self._since + self.p["settle_s"]
        moved = self._seen.move(fresh_after, self._ref, self._axis)
        if moved is not None and moved >= self.p["min_move_m"]:
            self.finish("done", moved_m=round(moved, 3))
            return None
        if elapsed < self.p["settle_s"] + self.p["observe_s"]:
            return None
        if moved is None and self._placed_by_operator():
            self.request_help(f"{self.p['object']} not seen by perception (its template is the operator's): "
                              "did it move?",
                              context={"unobserved": self.p["object"], "min_move_m": self.p["min_move_m"],
                                       "estimates": self._reference()},
                              responses=(Action.SKIP, Action.RETRY, Action.ABORT))
            return None
        if moved is None and self.p["vanish_ok"] and self._seen.vanished(fresh_after):
            began = memory_of(self).reference_began(self.p["step"])
            if self._seen.steady_before(began):
                self.finish("done", moved_m=None, vanished=True)
                return None
            seen, frames = self._seen.seen_before(began)
            self._not_moved(None, detail=f"{self.p['object']} not seen since the action, but it was seen in only "
                                         f"{seen} of {frames} frames before its step began: not seeing it now "
                                         "proves nothing")
            return None
        self._not_moved(moved)
        return None

    def _placed_by_operator(self) -> bool:
        """The object's template is the operator's: perception has not seen it, so not seeing it
        now proves nothing."""
        scene = self.services.scene
        return self.p["object"] in scene and scene.get(self.p["object"]).source == "operator"

    def on_help_response(self, request: PendingHelp, response: str, data: dict[str, Any]) -> None:
        if response == Action.SKIP:  # the operator saw it move
            self.finish("done", moved_m=None, seen_by="operator")
        elif response == Action.RETRY:  # the operator saw it where it was
            self._not_moved(None, detail=f"the operator saw {self.p['object']} still in place")
        else:
            super().on_help_response(request, response, data)

    def _not_moved(self, moved: float | None, detail: str | None = None) -> None:
        obj = self.p["object"]
        if detail is None:
            detail = (f"{obj} moved {moved * 100:.1f} cm, expected {self.p['min_move_m'] * 100:.0f} cm"
                      if moved is not None else f"{obj} not seen since the action")
        self.finish("failed", reason="not_moved", detail=detail, estimates=self._reference())

    def _reference(self) -> dict[str, Any]:
        """The reference position as help requests and failures report it (estimates)."""
        return {self.p["object"]: {"position": [round(float(v), 4) for v in self._ref]}}
