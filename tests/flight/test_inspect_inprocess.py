"""The whole inspect-rack mission in one process (sim host, autonomy, TaskForce engine) on a
ManualClock: one command, every slot looked into, and the final report's table judged against
the world's truth (bags with their own markers found where they are, a box and an empty slot
reported as no bag)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.robot.sim.world_spec import SLOTS, BagSpec, WorldSpec
from flight.simhost import SimHost
from scenarios.bench._linksim import offline_endpoint
from scenarios.judge import inspection_errors, judge_inspection
from shared.clock import ManualClock
from shared.protocol import Command, FinalReport, decode

MAX_SIM_S = 400.0  # a run still going after this has hung
WORLD = WorldSpec(bag=BagSpec(slot="lower-right", sideways_m=0.05, yaw_deg=5.0),
                  others={"lower-left": "single", "lower-middle": "box", "upper-left": "half",
                          "upper-middle": "empty", "upper-right": "single"})


@pytest.mark.slow
def test_inspect_rack_reports_every_slot_as_the_world_is(tmp_path: Path) -> None:
    clock = ManualClock()
    app = FlightApp(offline_endpoint(tmp_path, clock), clock, {})
    host = SimHost(tmp_path, clock, seed=2, world=WORLD)
    auto = Autonomy(app, host.robot, clock, tmp_path, "test", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    finals: list[FinalReport] = []
    send = app.endpoint.send

    def record(payload: bytes, **kw: Any) -> Any:
        message = decode(payload)
        if isinstance(message, FinalReport):
            finals.append(message)
        return send(payload, **kw)

    app.endpoint.send = record  # type: ignore[method-assign]
    try:
        command = Command("inspect-rack", {"observe_s": 2.0})
        app.dispatcher.resolve(command)(command, app)
        assert auto.engine is not None
        while not auto.engine.finished and clock.now() < MAX_SIM_S:
            if not auto.tick():
                break  # idle: a help request waits for the operator (none is expected)
            host.tick()
        truth = host.truth()
        print(f"inspect-rack in process: {clock.now():.1f} s of mission time")
    finally:
        auto.close()
        host.close()
    assert auto.engine.outcome == "succeeded" and auto.downlink.help_count == 0
    assert len(finals) == 1
    final = {"outcome": finals[0].outcome, "t": finals[0].t, "figures": finals[0].figures}
    table = finals[0].figures["inspection"]
    assert set(table) == set(SLOTS), table
    assert {s for s, row in table.items() if row["bag"]} == {"lower-left", "lower-right", "upper-left", "upper-right"}
    assert table["lower-right"]["bag"] == "ctb" and table["upper-left"]["bag"] == "bag_upper_left"
    assert inspection_errors(table, truth["slot_bags"], list(SLOTS), tolerance_m=0.01) == [], (table, truth["slot_bags"])
    verdict = judge_inspection(truth, final, list(SLOTS), help_requests=0, time_limit_s=300.0)
    assert verdict.outcome == "success", verdict
