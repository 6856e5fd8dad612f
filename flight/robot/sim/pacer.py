"""How simulated time relates to the mission clock (docs/contracts.md, "Time").

Three ways, chosen from the clock the robot is given:

* ``fast`` (:class:`ManualClock`): physics runs as fast as it can and advances the clock by
  exactly the simulated time (tests).
* ``master`` (:class:`SharedClock` opened as master): while physics runs the clock is frozen
  (rate 0) and advanced by each simulated chunk, so every process of the run sees mission time
  move exactly with the physics; between chunks it runs at ``idle_rate`` (the sim host gives
  :data:`WORK_RATE`, 0: while the robot works, mission time is the physics' alone, so the
  machine's speed and load never shift what the robot sees when, and a seed reproduces a trial);
  the autonomy lets it warp again once nothing runs.
* ``paced`` (:class:`WallClock`, or a shared clock this process does not own): physics is paced
  to the clock: after each chunk the pacer sleeps until the clock catches up (real time for a
  person watching; if physics is slower than the clock it simply runs behind).
"""

from __future__ import annotations

from typing import Callable, Literal

from shared.clock import Clock, ManualClock, SharedClock

__all__ = ["WORK_RATE", "Pacer"]

WORK_RATE = 0.0  # the scenario clock's rate between physics chunks while the robot works

Mode = Literal["fast", "master", "paced"]


class Pacer:
    """Runs ``step(chunk_seconds)`` callbacks until ``dt`` seconds have been simulated."""

    def __init__(self, clock: Clock, *, chunk: float = 0.02, idle_rate: float | None = None) -> None:
        if chunk <= 0:
            raise ValueError(f"chunk must be > 0 s, got {chunk}")
        self.clock = clock
        self.chunk = chunk
        self.mode: Mode
        if isinstance(clock, ManualClock):
            self.mode = "fast"
        elif isinstance(clock, SharedClock) and clock.master:
            self.mode = "master"
        else:
            self.mode = "paced"
        self.idle_rate = idle_rate
        if self.mode == "master" and idle_rate is None:
            self.idle_rate = clock.rate  # type: ignore[union-attr]
        self._frozen = False

    def run(self, dt: float, step: Callable[[float], None], *, idle_after: bool = True) -> None:
        """Simulate ``dt`` s in chunks; ``idle_after`` lets a master clock run again afterwards."""
        if dt < 0:
            raise ValueError(f"cannot advance by a negative time ({dt} s)")
        if self.mode == "fast":
            step(dt)
            self.clock.advance(dt)  # type: ignore[union-attr]
            return
        if self.mode == "master":
            self._run_master(dt, step)
            if idle_after:
                self.idle()
            return
        target = self.clock.now()
        done = 0.0
        while done < dt - 1e-12:
            h = min(self.chunk, dt - done)
            step(h)
            done += h
            target += h
            self.clock.sleep_until(target)

    def _run_master(self, dt: float, step: Callable[[float], None]) -> None:
        clock: SharedClock = self.clock  # type: ignore[assignment]
        if not self._frozen:
            clock.set_rate(0.0)
            self._frozen = True
        done = 0.0
        while done < dt - 1e-12:
            h = min(self.chunk, dt - done)
            step(h)
            clock.advance(h)
            done += h

    def idle(self) -> None:
        """Master mode: the robot is idle, let the clock run at the warp rate again."""
        if self.mode == "master" and self._frozen:
            self.clock.set_rate(float(self.idle_rate))  # type: ignore[union-attr, arg-type]
            self._frozen = False
