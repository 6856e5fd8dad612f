"""The flight computer's thinking as mission time: planning, IK and perception are not free.

A :class:`ComputeMeter` measures the CPU time of the work it wraps with the thread's own CPU
clock (``time.thread_time``: a loaded machine stretches wall time, not this), times
``scale`` (1 for this machine, 3-10 for a slower flight computer), and owes that much mission
time to the world: the flight loop lets it pass on the robot (physics goes on, the arm holds or
keeps following its trajectory) before the next look. So a trial's task time includes the
robot's computing, and ``total_s`` says how much of it that was.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["ComputeMeter", "MAX_COMPUTE_SCALE"]

MAX_COMPUTE_SCALE = 100.0  # a flight computer 100x slower than this machine is not modelled


class ComputeMeter:
    """CPU time of measured work, scaled, owed to the mission clock until taken."""

    def __init__(self, scale: float = 1.0) -> None:
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and 0.0 <= scale <= MAX_COMPUTE_SCALE):
            raise ValueError(f"compute_scale must be in 0..{MAX_COMPUTE_SCALE:g}, got {scale!r}")
        self.scale = float(scale)
        self.total_s = 0.0
        self._owed = 0.0
        self._depth = 0

    @contextmanager
    def measure(self) -> Iterator[None]:
        """Count the CPU time of the enclosed work (nested measures count once)."""
        self._depth += 1
        t0 = time.thread_time()
        try:
            yield
        finally:
            self._depth -= 1
            if self._depth == 0:
                spent = max(0.0, time.thread_time() - t0) * self.scale
                self.total_s += spent
                self._owed += spent

    def restart(self) -> None:
        """A new block starts: its computing counts from zero (what is owed still passes)."""
        self.total_s = 0.0

    def take_owed(self) -> float:
        """Mission seconds of computing not yet let pass on the robot; resets to zero."""
        owed, self._owed = self._owed, 0.0
        return owed
