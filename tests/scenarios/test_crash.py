"""The harness's flight crash: triggered by the flight's journal when the step's motion begins
(``after_s`` later), the mission clock run by the harness while the flight is down, frozen again
for the restart. The processes themselves: `scenarios run ... --fault flight_crash:...` and
tests/scenarios/test_mission.py."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from scenarios.crash import JOURNAL, FlightCrash, refuse_in_teleop
from scenarios.scenario_file import ScenarioError
from shared.clock import SharedClock

RATE = 200.0  # mission seconds per wall second: the test's waits are a few hundredths of a second


@dataclass
class Processes:
    """The runner's process control as FlightCrash uses it; records what it was asked to do."""

    clock_path: Path
    rate: float = RATE
    calls: list[tuple[str, str, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.clock = SharedClock(self.clock_path)

    def kill(self, name: str) -> None:
        self.calls.append(("kill", name, self.clock.now()))

    def start(self, name: str) -> None:
        self.calls.append(("start", name, self.clock.now()))


def _journal(run_dir: Path, *records: dict) -> None:
    with open(run_dir / JOURNAL, "a") as f:
        for rec in records:
            f.write(json.dumps(rec) + "\n")


def _poll_until(crash: FlightCrash, stack: Processes, state: str, wall_s: float = 5.0) -> None:
    end = time.monotonic() + wall_s
    while crash.state != state and time.monotonic() < end:
        crash.poll(stack)
        time.sleep(0.002)
    assert crash.state == state, crash.state


def test_the_flight_is_killed_when_the_steps_motion_began_and_restarted_after_the_downtime(tmp_path: Path):
    SharedClock.create(tmp_path / "clock.bin", rate=0.0, start=40.0)  # the flight froze it for physics
    stack = Processes(tmp_path / "clock.bin")
    crash = FlightCrash(tmp_path, "pull_bag", restart_after_s=10.0, after_s=2.0, say=lambda _: None)
    paths = ["remove_ctb", "remove_ctb.pull_bag", "remove_ctb.pull_bag.plan", "remove_ctb.pull_bag.execute"]
    _journal(tmp_path, {"k": "hdr", "root": "remove_ctb", "paths": paths, "t": 0.0},
             {"k": "st", "p": "remove_ctb.pull_bag", "s": 1, "t": 39.0},  # the step began: not yet
             {"k": "st", "p": "remove_ctb.pull_bag.plan", "s": 1, "t": 39.0})
    crash.poll(stack)
    assert crash.state == "armed"
    _journal(tmp_path, {"k": "st", "p": "remove_ctb.pull_bag.execute", "s": 1, "t": 39.5})  # the motion began
    crash.poll(stack)
    assert crash.state == "triggered" and crash.triggered_at == 39.5
    flight = SharedClock(tmp_path / "clock.bin", master=True)  # the flight runs the clock by its physics
    flight.advance(1.0)  # 41.0: not yet 2 s into the motion
    crash.poll(stack)
    assert crash.state == "triggered" and stack.calls == []
    flight.advance(1.0)
    crash.poll(stack)
    assert crash.state == "down" and stack.calls == [("kill", "flight", 42.0)]
    assert stack.clock.rate == RATE  # the harness runs the frozen clock while the flight is down
    _poll_until(crash, stack, "restarted")
    start = stack.calls[-1]
    assert start[:2] == ("start", "flight") and 52.0 <= start[2] < 52.0 + 0.1 * RATE
    assert stack.clock.rate == 0.0  # frozen for the restarted flight, its master, to run


def test_a_step_that_is_one_task_triggers_on_its_own_start(tmp_path: Path):
    SharedClock.create(tmp_path / "clock.bin", rate=0.0, start=30.0)
    stack = Processes(tmp_path / "clock.bin")
    crash = FlightCrash(tmp_path, "look", restart_after_s=0.0, say=lambda _: None)
    _journal(tmp_path, {"k": "hdr", "root": "remove_ctb", "paths": ["remove_ctb", "remove_ctb.look"], "t": 0.0},
             {"k": "st", "p": "remove_ctb.look", "s": 1, "t": 30.0})
    crash.poll(stack)
    crash.poll(stack)
    assert [c[0] for c in stack.calls] == ["kill"] and crash.state == "down"


def test_flight_crash_is_refused_in_teleoperation():
    refuse_in_teleop([("flight_crash", {"step": "pull_bag", "restart_after_s": 10.0})], "supervisory")
    with pytest.raises(ScenarioError, match="needs --mode supervisory"):
        refuse_in_teleop([("flight_crash", {"step": "pull_bag", "restart_after_s": 10.0})], "teleop")
