"""One clock for every timer: retransmission, expiry, link delay, physics, task timeouts.

Nothing in the project calls ``time.time()`` for mission time; it asks a :class:`Clock`.
Three implementations share one protocol:

* :class:`WallClock` -- real operation, mission time is UNIX time.
* :class:`SharedClock` -- scenarios and tests. A piecewise-linear clock kept in a small
  memory-mapped file, so that every process of a run (ground, link emulator, flight) reads
  the same accelerated mission time. One process, the master, may *rebase* it (change its
  rate, or advance it in steps while it runs physics); the others only read.
* :class:`ManualClock` -- unit tests in one process: time moves only when told.
"""

from __future__ import annotations

import mmap
import os
import struct
import threading
import time
from pathlib import Path
from typing import Protocol, runtime_checkable

__all__ = ["Clock", "WallClock", "SharedClock", "ManualClock", "clock_from_spec"]

# Layout: seq (u64, odd while writing), sim0 (f64), wall0 (f64), rate (f64).
_LAYOUT = struct.Struct("<Qddd")
_POLL_WALL_S = 0.002


@runtime_checkable
class Clock(Protocol):
    """Mission time in seconds, and sleeping on it."""

    def now(self) -> float:
        """Current mission time (s)."""
        ...

    def sleep(self, dt: float) -> None:
        """Block the calling thread for ``dt`` seconds of mission time."""
        ...

    def sleep_until(self, t: float) -> None:
        """Block until mission time reaches ``t``."""
        ...

    def wall_timeout(self, dt: float) -> float:
        """Wall seconds to wait for ``dt`` mission seconds at the current rate (for
        blocking APIs such as ``queue.get(timeout=...)``); never more than 1 s, so a caller
        re-checks the clock after a rate change."""
        ...


class WallClock:
    """Mission time is wall time (real operation)."""

    def now(self) -> float:
        return time.time()

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)

    def sleep_until(self, t: float) -> None:
        self.sleep(t - self.now())

    def wall_timeout(self, dt: float) -> float:
        return max(0.0, min(dt, 1.0))


class SharedClock:
    """An accelerated mission clock shared by all processes of one run through a file.

    ``now = sim0 + (wall - wall0) * rate``. Readers use a seqlock, so a reader never sees
    a half-written rebase. Only the process that opened the clock with ``master=True``
    may call :meth:`rebase`, :meth:`set_rate` or :meth:`advance`.
    """

    def __init__(self, path: str | os.PathLike[str], *, master: bool = False) -> None:
        self.path = Path(path)
        self.master = master
        fd = os.open(self.path, os.O_RDWR if master else os.O_RDONLY)
        try:
            access = mmap.ACCESS_WRITE if master else mmap.ACCESS_READ
            self._map = mmap.mmap(fd, _LAYOUT.size, access=access)
        finally:
            os.close(fd)
        self._lock = threading.Lock()
        self._read()  # fail early on a bad file

    @classmethod
    def create(
        cls, path: str | os.PathLike[str], *, rate: float, start: float = 0.0
    ) -> "SharedClock":
        """Write a fresh clock file at mission time ``start`` running ``rate`` x wall time."""
        if rate < 0:
            raise ValueError(f"clock rate must be >= 0, got {rate}")
        tmp = Path(f"{path}.tmp")
        tmp.write_bytes(_LAYOUT.pack(0, float(start), time.monotonic(), float(rate)))
        os.replace(tmp, path)
        return cls(path, master=True)

    def _read(self) -> tuple[float, float, float]:
        while True:
            seq, sim0, wall0, rate = _LAYOUT.unpack_from(self._map, 0)
            if seq % 2:
                continue
            seq2 = _LAYOUT.unpack_from(self._map, 0)[0]
            if seq2 == seq:
                return sim0, wall0, rate

    @property
    def rate(self) -> float:
        return self._read()[2]

    def now(self) -> float:
        sim0, wall0, rate = self._read()
        return sim0 + (time.monotonic() - wall0) * rate

    def rebase(self, *, rate: float, advance: float = 0.0) -> float:
        """Master only: continue from now (+ ``advance`` s) at ``rate``. Returns the new now."""
        if not self.master:
            raise PermissionError("only the clock master may rebase the shared clock")
        if rate < 0 or advance < 0:
            raise ValueError("the mission clock never runs backwards")
        with self._lock:
            seq, sim0, wall0, old_rate = _LAYOUT.unpack_from(self._map, 0)
            wall = time.monotonic()
            now = sim0 + (wall - wall0) * old_rate + advance
            _LAYOUT.pack_into(self._map, 0, seq + 1, sim0, wall0, old_rate)
            _LAYOUT.pack_into(self._map, 0, seq + 2, now, wall, float(rate))
            return now

    def set_rate(self, rate: float) -> float:
        """Master only: change the acceleration from now on."""
        return self.rebase(rate=rate)

    def advance(self, dt: float) -> float:
        """Master only: jump forward ``dt`` seconds, keeping the rate (physics stepping)."""
        return self.rebase(rate=self.rate, advance=dt)

    def sleep_until(self, t: float) -> None:
        while True:
            remaining = t - self.now()
            if remaining <= 0:
                return
            rate = self.rate
            wall = remaining / rate if rate > 0 else _POLL_WALL_S
            time.sleep(min(wall, _POLL_WALL_S) if wall < 0.05 else min(wall, 0.05))

    def sleep(self, dt: float) -> None:
        self.sleep_until(self.now() + dt)

    def wall_timeout(self, dt: float) -> float:
        rate = self.rate
        if rate <= 0:
            return _POLL_WALL_S
        return max(0.0, min(dt / rate, 1.0))


class ManualClock:
    """Time moves only through :meth:`advance` (single-process unit tests).

    ``sleep`` advances the clock itself, so code that sleeps runs instantly and
    deterministically.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)
        self._lock = threading.Lock()

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> float:
        if dt < 0:
            raise ValueError("the mission clock never runs backwards")
        with self._lock:
            self._t += dt
            return self._t

    def sleep(self, dt: float) -> None:
        if dt > 0:
            self.advance(dt)

    def sleep_until(self, t: float) -> None:
        self.sleep(t - self._t)

    def wall_timeout(self, dt: float) -> float:
        return 0.0


def clock_from_spec(spec: str | None, *, master: bool = False) -> Clock:
    """``None``/``"wall"`` -> :class:`WallClock`; a path -> :class:`SharedClock` on that file."""
    if spec in (None, "", "wall"):
        return WallClock()
    return SharedClock(spec, master=master)
