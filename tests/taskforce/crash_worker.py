"""A flight-like process for the crash test: runs a five-step block with a journal until killed.

usage: python -m tests.taskforce.crash_worker JOURNAL LOG SLOW_STEP"""

from __future__ import annotations

import sys
import time

from flight.taskforce import BlockSpec, Engine, build
from shared.clock import ManualClock
from tests.taskforce.helpers import REG


def crash_spec(log: str, slow: str) -> BlockSpec:
    spec = BlockSpec("crash_block")
    for name in ("s1", "s2", "s3", "s4", "s5"):
        kind = "unsafe_step" if name == "s3" else "logged_step"
        spec.add(name, kind, log=log, ticks=10_000_000 if name == slow else 3)
    spec.chain("s1", "s2", "s3", "s4", "s5")
    spec.connect("s5.done", "self.succeeded")
    return spec


def main() -> None:
    journal, log, slow = sys.argv[1:4]
    clock = ManualClock()
    engine = Engine(build(crash_spec(log, slow), "crash_block", REG), clock, journal=journal)
    engine.start()
    while True:  # the flight loop: poll (nothing here), tick
        engine.tick()
        clock.advance(0.01)
        time.sleep(0.001)


if __name__ == "__main__":
    main()
