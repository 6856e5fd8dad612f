"""Backing off a contact: the hand opens where it is and the arm goes back along the step's
contact path to where that motion began.

A grasp that closed on too little (one finger on the bar) leaves the hand on the handle, the
palm touching it: no plan may start in contact, so every re-plan of the grasp fails there. Backed
off, the re-plan starts where the first plan's approach did, clear of the object."""

from __future__ import annotations

import numpy as np

from flight.robot.interface import HandPreset
from flight.task_library.affordance import back_along, on_contact_path
from flight.task_library.memory import ContactPath, memory_of
from flight.taskforce import ElementEvent, Param, Task, register_task
from shared.states import ElementState

__all__ = ["BackOffStep"]


@register_task("back_off_step")
class BackOffStep(Task):
    """Opens the hand of ``step``'s contact path the arm is on to the shape it had on that path
    (open where it closed there) and reverses the path to its start; done at once where the arm
    is on none of the step's contact paths (nothing to undo: the re-plan decides), failed when
    the e-stop holds the arm or the motion back stops."""

    outcomes = ("done", "failed")
    params = (
        Param("step", str, required=True, doc="the step whose contact is backed off (its plan's name)"),
        Param("open_s", float, 1.0, (0.5, 10.0), doc="the fingers take 0.5 s or more to open"),
    )
    repeat_safe = True  # backed off already, the arm is on its path's start: nothing more to do

    def on_start(self, event: ElementEvent) -> str | None:
        self._path: ContactPath | None = None
        self._moving = False
        s = self.services
        if s.robot.fault_state().estop:
            self.finish("failed", reason="estop", detail="the e-stop holds the arm: nothing may move until the reset")
            return None
        found = on_contact_path(memory_of(self).contact_paths(self.p["step"]), s.robot.joint_state())
        if found is None:
            return self._done(f"not on a contact path of {self.p['step']!r}: nothing to back off")
        self._path = found[0]
        # the shape the hand came in: its fingers were clear of what is around them then
        came = self._path.hand
        s.robot.set_hand(self._path.side, HandPreset.OPEN if came is HandPreset.POWER else came)
        self._since = self.now
        return None

    def update(self) -> str | None:
        s, path = self.services, self._path
        if path is None:
            return None
        if not self._moving:
            if self.now - self._since < self.p["open_s"]:
                return None
            state = s.robot.joint_state()
            q = np.array([state.get(n) for n in path.joints])
            k = int(np.argmin(np.max(np.abs(path.path - q), axis=1)))
            if k == 0:
                return self._done(f"the hand opened at the start of {path.waypoint}")
            s.robot.start_trajectory(back_along(path, state, k, s.planner.limits(path.side)))
            self._moving = True
            return None
        status = s.robot.trajectory_status()
        if status.active:
            return None
        if status.aborted_reason:
            self.finish("failed", reason="collision",
                        detail=f"backing off {path.waypoint} stopped ({status.aborted_reason})")
            return None
        return self._done(f"the hand opened and backed off {path.waypoint} along its path")

    def _done(self, detail: str) -> str | None:
        self.finish("done", detail=detail)
        return None

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        if self._path is not None:  # on back from where the pause left the arm
            self._moving, self._since = False, self.now

    def on_terminate(self, state: ElementState) -> None:
        if state is not ElementState.SUCCEEDED:
            self.services.robot.stop()
