"""A block's time as the final report counts it: what the robot computed (the compute meter)
and what it waited for the operator (help, e-stop, pause), kept in the store as ``mission.time``
so the figures of a mission restarted after a crash count the time before it too. And the
scenario clock's warp: it runs at the scenario's idle rate only while nothing runs.
"""

from __future__ import annotations

from flight.compute import ComputeMeter
from flight.robot.sim.pacer import WORK_RATE
from shared.clock import Clock, SharedClock
from shared.store import Store

__all__ = ["MissionTime", "STORE_KEY"]

STORE_KEY = "mission.time"  # {"compute_s", "waiting_s"} of the running block so far


class MissionTime:
    """The running block's computing and waiting, and the clock's warp between blocks."""

    def __init__(self, clock: Clock, store: Store, compute: ComputeMeter, warp: float | None) -> None:
        self.clock, self.store, self.compute = clock, store, compute
        self.waiting_s = 0.0
        self._wait_since: float | None = None
        # the scenario clock's idle rate (a restarted master may find the clock frozen mid-physics)
        self._warp = warp if isinstance(clock, SharedClock) and clock.master else None

    def restart(self) -> None:
        """A new block: its computing and waiting count from zero."""
        self.waiting_s, self._wait_since = 0.0, None
        self.compute.restart()

    def clear(self) -> None:
        """A new mission: nothing spent yet in the store either (call inside its transaction)."""
        self.store.put(STORE_KEY, {"compute_s": 0.0, "waiting_s": 0.0})

    def save(self) -> None:
        """What was computed and waited so far, kept for a restart."""
        self.store.put(STORE_KEY, {"compute_s": self.compute.total_s, "waiting_s": self.waiting_s})

    def restore(self) -> None:
        """After a crash: the mission's time so far, as last kept."""
        spent = self.store.get(STORE_KEY) or {}
        self.compute.total_s = float(spent.get("compute_s", 0.0))
        self.waiting_s = float(spent.get("waiting_s", 0.0))

    def figures(self) -> dict[str, float]:
        return {"compute_s": round(self.compute.total_s, 3), "waiting_s": round(self.waiting_s, 3)}

    def waiting(self) -> None:
        """The block is paused or an e-stop awaits its reset: the robot waits for the operator."""
        if self._wait_since is None:
            self._wait_since = self.clock.now()

    def waited(self) -> None:
        """The robot works again: the wait since :meth:`waiting` is over."""
        if self._wait_since is not None:
            self.waiting_s += max(0.0, self.clock.now() - self._wait_since)
            self._wait_since = None

    def hold(self) -> None:
        """Work under way: the scenario clock stops warping at once (planning before the first
        motion must not count x the warp rate); from here it moves with the physics."""
        if self._warp is not None and self._warp != WORK_RATE and self.clock.rate == self._warp:  # type: ignore[attr-defined]
            self.clock.set_rate(WORK_RATE)  # type: ignore[attr-defined]

    def idle(self) -> None:
        """Nothing runs: let the scenario clock warp again (the robot holds still)."""
        if self._warp is not None and self.clock.rate != self._warp:  # type: ignore[attr-defined]
            self.clock.set_rate(self._warp)  # type: ignore[attr-defined]
