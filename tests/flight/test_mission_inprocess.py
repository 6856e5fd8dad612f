"""The whole remove-ctb mission in one process (sim host, autonomy, TaskForce engine) on a
ManualClock, judged by the world oracle: strap released, bag >= 0.3 m out and clear of the
rack (held in the hand, not dropped), no e-stop, the engine's outcome ``succeeded``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.simhost import SimHost
from shared.clock import ManualClock
from shared.delivery import Endpoint
from shared.protocol import Command
from shared.store import Store

NOMINAL_LIMIT_S = 180.0  # issue 7: nominal within 180 s of simulated time
MAX_SIM_S = 300.0  # a run still going after this has hung
DISPLACED = [{"name": "marker_displaced", "params": {"object": "restraint", "offset_m": [0, 0, -0.02]}}]
# the bag's markers 5 mm off in x/y/z and turned 2 deg: its estimate is off by as much
CTB_OFF = [{"name": "marker_displaced",
            "params": {"object": "ctb", "offset_m": [0.005, -0.005, -0.005], "rot_deg": [0, 0, 2]}}]


@dataclass
class MissionRun:
    outcome: str | None
    sim_s: float
    truth: dict[str, Any]
    bag_z_after_hold: float
    counters: dict[str, int]
    help_requests: int
    recovered: list[str]  # elements whose recovery (tactile search) ended done


def run_mission(run_dir: Path, seed: int, faults: list[dict[str, Any]]) -> MissionRun:
    clock = ManualClock()
    app = FlightApp(Endpoint("f", "g", Store(run_dir / "flight.db"), clock, lambda _b: None), clock, {})
    host = SimHost(run_dir, clock, seed=seed, faults=faults)
    auto = Autonomy(app, host.robot, clock, run_dir, "test", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    try:
        auto._cmd_mission(Command("remove-ctb", {}), app)
        assert auto.engine is not None
        recovered: list[str] = []
        auto.engine.on_event(lambda ev: recovered.append(ev.source)
                             if ev.source.endswith(".recover") and ev.name == "done" else None)
        while not auto.engine.finished and clock.now() < MAX_SIM_S:
            if not auto.tick():
                break  # idle: a help request waits for the operator
            host.tick()
        sim_s = clock.now()
        truth = host.truth()
        host.robot.advance(3.0)  # still held 3 s later: carried, not balanced on a falling path
        return MissionRun(auto.engine.outcome, sim_s, truth, host.oracle.object_pose("ctb").position[2],
                          dict(auto.services.counters), auto._help_count, recovered)
    finally:
        auto.close()
        host.close()


def _assert_success(run: MissionRun) -> None:
    t = run.truth
    assert run.outcome == "succeeded", (run.outcome, run.help_requests, t)
    assert t["strap_released"], t
    assert t["bag_out_m"] >= 0.3, t
    assert t["bag_clear"], t
    assert not t["estop"], t
    assert run.bag_z_after_hold > 0.9, run.bag_z_after_hold  # in the hand, not on the floor (~0.2 m)


@pytest.mark.slow
def test_nominal_mission_succeeds_without_help(tmp_path: Path) -> None:
    run = run_mission(tmp_path, seed=3, faults=[])
    _assert_success(run)
    assert run.help_requests == 0
    assert run.sim_s <= NOMINAL_LIMIT_S, run.sim_s


@pytest.mark.slow
def test_displaced_marker_is_saved_by_the_tactile_search(tmp_path: Path) -> None:
    # the restraint marker 2 cm low: the press misses, the check fails, the step is redone once,
    # then the tactile search finds the button; no help request is needed
    run = run_mission(tmp_path, seed=1, faults=DISPLACED)
    _assert_success(run)
    assert run.recovered == ["remove_ctb.press_buckle.recover"], run.recovered
    assert run.counters.get("recoveries_tactile") == 1, run.counters
    assert run.help_requests == 0


@pytest.mark.slow
def test_bag_estimate_off_5mm_and_2deg_still_hooks_and_carries(tmp_path: Path) -> None:
    # once a hard squeeze on the bag's top with this error: the bag rolled over in the pull
    run = run_mission(tmp_path, seed=2, faults=CTB_OFF)
    _assert_success(run)
    assert run.help_requests == 0
    assert run.sim_s <= NOMINAL_LIMIT_S, run.sim_s
