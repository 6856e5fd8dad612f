"""The runner's limits: how long it waits for a final report (long enough for a copy lost on
the way), and its stall watch: a mission clock that stands still means a stuck flight, except
while a restarted flight is still starting (it holds the clock until its world is back)."""

from __future__ import annotations

import time
from types import SimpleNamespace

from scenarios.mission import ClockStall, wait_limits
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


def test_the_runner_waits_for_a_command_or_report_lost_once_on_a_long_link() -> None:
    # 3 min each way, a 300 s task: the command lost once is taken for an outage (its ack is due
    # after ~1.2 round trips), a probe goes up and is answered, the command goes again, the robot
    # works, the result comes down: ~3.2 round trips and the task, not one round trip
    stack = SimpleNamespace(link=SimpleNamespace(rtt_s=360.0), rate=180.0)
    mission, wall = wait_limits(stack, 300.0, None)
    assert mission >= 300.0 + 3.5 * 360.0
    assert wall >= 4 * 300.0  # the wall limit is for a hung trial, not a slow link
