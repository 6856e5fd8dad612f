"""The runner's stall watch: a mission clock that stands still means a stuck flight, except
while a restarted flight is still starting (it holds the clock until its world is back)."""

from __future__ import annotations

import time

from scenarios.mission import ClockStall
from shared.clock import ManualClock


def test_a_clock_standing_still_is_a_stall_unless_the_flight_was_restarted_since() -> None:
    clock = ManualClock()
    started: dict[str, float] = {}
    stall = ClockStall(clock, 0.1, started=started, restart_wall_s=30.0)
    assert stall.poll() is None
    time.sleep(0.25)
    assert "stood still" in (stall.poll() or "")
    clock.advance(1.0)
    assert stall.poll() is None  # it moved: the watch starts again
    started["flight"] = time.monotonic()  # a crash's restart, after the clock last moved
    time.sleep(0.25)
    assert stall.poll() is None  # still starting: it has its start-up allowance
    clock.advance(1.0)
    assert stall.poll() is None
    time.sleep(0.25)
    assert "stood still" in (stall.poll() or "")  # up and moving once: the usual limit again
