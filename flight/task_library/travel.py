"""Travelling between racks with a held bag: the base's route planned collision-free against
the map with the bag carried along (:mod:`flight.planning.base_route`), timed within the
carriage's limits, watched on the wrist force as a carry is."""

from __future__ import annotations

import numpy as np

from flight.planning.base_route import BASE_JOINTS, plan_base_route
from flight.planning.trajectory import JointLimits, time_parameterize
from flight.robot.description import command_speeds
from flight.task_library.standing import PullNearObject
from flight.taskforce import Param, register_task

__all__ = ["TravelToSlot"]


@register_task("travel_to_slot")
class TravelToSlot(PullNearObject):
    """Goes to a standing place by slot ``slot`` (``stand_off`` in its frame: the map's until its
    rack is located) along a planned route, holding ``holding`` (a scene object, or "" for an
    empty hand); the station's other joints move with the base along the route. A route that
    cannot be found fails ``no_route`` naming what is in the way; a wrist force above the
    template's carry waypoint stops the move (a bag caught on something)."""

    params = PullNearObject.params + (
        Param("holding", str, "", doc="the scene object the hand holds: carried along and kept clear of the map"),
        Param("held_clearance_m", float, 0.03, (0.0, 0.3), doc="the held object's clearance from the map's boxes"),
        Param("acceleration", float, 0.05, (0.005, 1.0), doc="m/s^2 and rad/s^2 of the base along the route"),
    )

    def _begin(self) -> None:
        robot, names = self.services.robot, self._names
        state = robot.joint_state()
        goal = dict(zip(names, self._goal))
        if not set(BASE_JOINTS) <= set(goal):
            self.finish("failed", reason="bad_params", detail=f"the travel needs a standing place ({BASE_JOINTS})")
            return
        if self.p["holding"] and self.p["holding"] not in self.services.scene:
            self.finish("failed", reason="no_template", detail=f"no template for {self.p['holding']} (the held "
                        f"object) in the scene: its place in the hand is not known")
            return
        route, why = plan_base_route(self.services.planner.world, state, goal, held=self.p["holding"],
                                     held_clearance=self.p["held_clearance_m"])
        if route is None:
            self.finish("failed", reason="no_route", detail=why)
            return
        q0 = np.array([state.get(n) for n in names])
        steps = np.linalg.norm(np.diff(route[:, :2], axis=0), axis=1) + np.abs(np.diff(route[:, 2]))
        share = np.concatenate([[0.0], np.cumsum(steps)]) / max(float(np.sum(steps)), 1e-9)
        path = q0[None, :] + share[:, None] * (self._goal - q0)[None, :]  # the other joints along the route
        for k, name in enumerate(BASE_JOINTS):
            path[:, names.index(name)] = route[:, k]
        limits = JointLimits(self.p["speed"] * np.array(command_speeds(names)), np.full(len(names), self.p["acceleration"]))
        trajectory = time_parameterize(names, path, limits)
        robot.start_trajectory(trajectory)
        self._deadline = self.now + 2 * float(trajectory.times[-1]) + 5.0
