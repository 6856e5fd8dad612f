"""Joint-space planning with OMPL (RRTConnect by default; any geometric planner by name).

Validity comes from a :class:`CollisionChecker`. OMPL's own checks happen only at its
resolution, so callers re-check the returned path densely. ``bool(status)`` is also True for
approximate solutions: only an exact solution path counts.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from flight.planning.collision import CollisionChecker

__all__ = ["JointPath", "JointSpacePlanner", "PLANNERS"]

ou.setLogLevel(ou.LogLevel.LOG_NONE)

PLANNERS = {
    "RRTConnect": og.RRTConnect,
    "RRT": og.RRT,
    "RRTstar": og.RRTstar,
    "InformedRRTstar": og.InformedRRTstar,
    "AORRTC": og.AORRTC,
    "PRM": og.PRM,
    "PRMstar": og.PRMstar,
    "KPIECE1": og.KPIECE1,
    "BKPIECE1": og.BKPIECE1,
    "LBKPIECE1": og.LBKPIECE1,
}


@dataclass(frozen=True)
class JointPath:
    exact: bool
    path: np.ndarray | None  # (M, n) vertices, start first, goal last
    ms: float
    status: str


class JointSpacePlanner:
    def __init__(
        self,
        planner: str = "RRTConnect",
        *,
        time_limit: float = 1.0,
        simplify_rounds: int = 3,
        check_step: float = 0.01,
    ) -> None:
        if planner not in PLANNERS:
            raise ValueError(f"unknown OMPL planner {planner!r}; known: {sorted(PLANNERS)}")
        self.planner = planner
        self.time_limit = time_limit
        self.simplify_rounds = simplify_rounds
        self.check_step = check_step  # rad between OMPL's motion checks
        self._asked: dict[int, int] = {}  # query seed -> times planned

    def plan(
        self, checker: CollisionChecker, lower: np.ndarray, upper: np.ndarray, start: np.ndarray, goal: np.ndarray
    ) -> JointPath:
        t0 = time.perf_counter()
        n = len(start)
        # the same query gives the same path, however loaded the machine is: OMPL's random
        # streams are seeded from the query and how often it was asked before (a replan of a
        # failed query draws anew), and the simplification does a fixed amount of work
        # instead of running for a time budget
        key = _query_seed(start, goal)
        self._asked[key] = self._asked.get(key, 0) + 1
        ou.RNG.setSeed((key + 7919 * (self._asked[key] - 1)) % 2**32 or 1)
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(lower[i]))
            bounds.setHigh(i, float(upper[i]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(lambda s: bool(checker.valid(np.array(s[0:n]))))
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(min(0.5, self.check_step / max(space.getMaximumExtent(), 1e-9)))
        a, b = space.allocState(), space.allocState()
        for i in range(n):
            a[i] = float(np.clip(start[i], lower[i], upper[i]))
            b[i] = float(np.clip(goal[i], lower[i], upper[i]))
        ss.setStartAndGoalStates(a, b)
        ss.setPlanner(PLANNERS[self.planner](si))
        status = ss.solve(self.time_limit)
        name = status.asString()
        if not ss.haveExactSolutionPath():
            return JointPath(False, None, (time.perf_counter() - t0) * 1e3, name)
        p = ss.getSolutionPath()
        simplifier = og.PathSimplifier(si)
        for _ in range(self.simplify_rounds):
            simplifier.reduceVertices(p)
            simplifier.collapseCloseVertices(p)
        simplifier.smoothBSpline(p, 3)
        path = np.array([p.getState(i)[0:n] for i in range(p.getStateCount())])
        path[0], path[-1] = start, goal
        return JointPath(True, path, (time.perf_counter() - t0) * 1e3, name)


def _query_seed(start: np.ndarray, goal: np.ndarray) -> int:
    """A seed from the query's start and goal (to 1e-6 rad): equal queries plan equally."""
    data = np.round(np.concatenate([start, goal]), 6).tobytes()
    return zlib.crc32(data) or 1
