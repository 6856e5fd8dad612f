"""The suite's small sweep (issue 8): the nominal mission over lunar on the accelerated mission
clock, one seed, through the real sweep engine (`scenarios sweep`, every trial its own
`scenarios run` with the three processes), checked trial by trial.

The five-seed nominal and the paper's twenty-trial figures are measured by `scenarios sweep`
(benchmarks, not tests); this keeps the suite's share of them small enough to run every time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.__main__ import app

pytestmark = pytest.mark.slow

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "remove-ctb-latency-smoke.yaml"
TIME_LIMIT_S = 180.0  # the paper: under 5 minutes; the issue: within 180 s of simulated time
# the overview row of the condition: 1 trial, succeeded without help
OVERVIEW_ROWS = ("| lunar-supervisory | supervisory | 1.28 s | 1% | 1 | 100% | 0% | 0% |",)


def _why(row: dict) -> str:
    keep = ("condition", "seed", "outcome", "failure_reason", "help_requests", "operator_commands",
            "task_time_s", "sim_time_s", "added_round_trips", "bytes_by_type", "trial_dir")
    return str({k: row.get(k) for k in keep})


@pytest.mark.timeout(900)
def test_nominal_mission_over_lunar(tmp_path: Path) -> None:
    """One command, no help, a few KB on the link, verified recordings; the operator waits the
    robot's time plus about one round trip (not one per step)."""
    out = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["sweep", str(SCENARIO), "--workers", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = json.loads((out / "results.json").read_text())
    assert [(r["link"], r["seed"]) for r in rows] == [("lunar", 1)]
    for r in rows:
        assert r["outcome"] == "success", _why(r)
        assert r["operator_commands"] == 1 and r["help_requests"] == 0, _why(r)
        assert r["task_time_s"] <= TIME_LIMIT_S, _why(r)
        assert r["bytes_up"] <= 2 * 1024, _why(r)
        assert r["bytes_down"] <= 64 * 1024, _why(r)
        assert set(r["recordings_verified"]) >= {"flight.rrd", "ground.rrd"}, _why(r)
        assert set(r["recordings_verified"].values()) == {"ok"}, r["recordings_verified"]
    md = (out / "results.md").read_text()
    for line in OVERVIEW_ROWS:
        assert line in md, md
    for r in rows:
        assert r["sim_time_s"] > r["rtt_profile_s"], _why(r)  # the command goes up, the result comes down
        assert 0.9 <= r["added_round_trips"] <= 1.5, _why(r)
