"""The mission end to end (issue 7, "Must show"): the three real processes, the simulated robot,
the scripted operator (or a person's clicks in the browser station), the judge on the world's truth. Each case is one `scenarios run
remove-ctb` trial (minutes of wall time each: these are the slowest tests of the project)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from ground.console import Console
from ground.web.geometry import template_pose
from scenarios.run import run_remove_ctb
from scenarios.sweep import SUMMARY_KEYS
from shared.auth import generate_key
from tests.ground.web_station import CHROMIUM_ARGS, chromium, login, serve

pytestmark = pytest.mark.slow

TIME_LIMIT_S = 180.0  # the paper: under 5 minutes; the issue: within 180 s of simulated time
# a trial with a recovery and an operator's answer: at R2's joint speeds the tactile search alone
# may use its whole 150 s budget before the robot asks
HELP_TIME_LIMIT_S = 420.0


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    path = tmp_path_factory.mktemp("keys")
    generate_key(path, "test")
    return path


def quick_operator(tmp_path: Path, extra: str = "", response_s: float = 2.0) -> Path:
    """A scripted operator that decides in 2 s (the modelled ~20 s is for sweeps): short tests."""
    path = tmp_path / "operator.yaml"
    path.write_text(f"response_time_s: {{distribution: fixed, value: {response_s}}}\n" + extra)
    return path


def trial(tmp_path: Path, keys: Path, *, link: str = "lunar", seed: int = 0, faults=(), on_tick=None,
          time_limit: float = TIME_LIMIT_S, operator_extra: str = "", params: dict | None = None,
          operator_response_s: float = 2.0) -> dict:
    summary = run_remove_ctb(link=link, seed=seed, faults=list(faults), time_limit=time_limit,
                             operator=quick_operator(tmp_path, operator_extra, operator_response_s),
                             out=tmp_path / f"run-{seed}", keys_dir=keys,
                             say=lambda text: None, on_tick=on_tick, mission_params=params)
    assert all(k in summary for k in SUMMARY_KEYS)
    assert not summary.get("could_not_run"), summary["failure_reason"]
    assert summary["transport"] == {"tls": True, "access_control": True, "routers": 2}  # secure by default
    # the params the command was sent with: the bag's slot (the task file's $world.bag.slot), and the test's
    assert summary["params"] == {"slot": summary["world"]["bag"]["slot"], **(params or {})}
    sent = [json.loads(args) for name, args in downlink_commands(summary) if name == "remove-ctb"]
    assert sent[0] == summary["params"], sent
    return summary


def downlink(summary: dict, sql: str) -> list[tuple]:
    conn = sqlite3.connect(f"file:{summary['logs']}/ground.db?mode=ro", uri=True)
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def downlink_commands(summary: dict) -> list[tuple]:
    """The station's commands of the run: (name, args JSON)."""
    conn = sqlite3.connect(f"file:{summary['logs']}/ground.db?mode=ro", uri=True)
    try:
        return conn.execute("SELECT name, args FROM commands ORDER BY rowid").fetchall()
    finally:
        conn.close()


def why(summary: dict) -> str:
    keep = ("outcome", "failure_reason", "help_requests", "operator_decisions", "final_report", "task_time_s",
            "runner_stop", "logs")
    return str({k: summary.get(k) for k in keep})


def _nudge_in_the_browser(run_dir: Path, keys: Path, clock, request, shots: Path) -> dict:
    """A person at the station: the help page in headless chromium, the robot's template of the
    restraint on the snapshot, nudged in 5 mm steps onto the buckle the picture shows (the test
    stands in for the person's eyes with the world's truth, as the scripted operator does), sent."""
    console = Console(run_dir, keys_dir=keys, clock=clock)
    served = serve(run_dir, console)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
            try:
                page = login(browser, served, f"/help/{request.id}")
                page.wait_for_function("() => window.r2.drawn !== null")
                req = json.loads(page.evaluate("() => JSON.stringify(req)"))
                [tv] = [t for t in console.message(request.row).view.templates if t.object == "restraint"]
                placed, turn = template_pose(tv)
                truth = json.loads((run_dir / "truth.json").read_text())["objects"]["restraint"]["position"]
                steps = np.round(turn.inv().apply(np.asarray(truth) - placed) / 0.005).astype(int)  # object frame
                page.select_option("#adjust-object", "restraint")
                for axis, n in zip(("dx", "dy", "dz"), steps):
                    for _ in range(abs(int(n))):
                        page.click(f"#nudge-{axis}-{'plus' if n > 0 else 'minus'}")
                page.wait_for_function("() => moved !== null")
                page.screenshot(path=str(shots / "help-nudged.png"))
                page.click("#adjust-send")
                page.wait_for_function("() => document.getElementById('status').textContent.includes('adjust')")
                return {"request": req, "steps": steps.tolist()}
            finally:
                served.browsers.clear()  # closed with the browser
                browser.close()
    finally:
        served.stop()


def test_restraint_marker_beyond_the_search_asks_once_and_the_operators_adjust_finishes_it(tmp_path, keys):
    # the marker 3.5 cm to the side and 2.5 cm low (4.3 cm): past the tactile search's 3 cm ring
    # (which finds a marker 2 cm low on its own: tests/flight/test_mission_inprocess.py)
    # the search's budget cut to 60 s by the command (its default, 150 s, is for a patient robot).
    # The operator answers in the browser station (the scripted one would take an hour)
    answered: dict = {}

    def operator_at_the_station(stack, console) -> None:
        pending = console.help_requests()
        if pending and not answered:
            answered.update(_nudge_in_the_browser(stack.run_dir, keys, stack.clock, pending[0], tmp_path))

    s = trial(tmp_path, keys, faults=["marker_displaced:object=restraint,offset_m=[0,0.035,-0.025]"],
              time_limit=HELP_TIME_LIMIT_S, params={"search_budget_s": 60.0}, on_tick=operator_at_the_station,
              operator_response_s=3600.0)
    assert s["outcome"] == "success_with_help", why(s)
    events = [r[0] for r in downlink(s, "SELECT json_extract(body, '$.name') FROM downlink WHERE type='Event'")]
    assert "recover" in events  # the press missed, the check caught it, the robot tried on its own first
    assert s["help_requests"] == 1 and not s["operator_decisions"], why(s)  # none by the script
    [asked] = s["help_asked"]  # the summary keeps the request the person answered, not only the script's
    assert "search_exhausted" in asked["reason"], why(s)
    req = answered["request"]
    assert "search_exhausted" in req["reason"] and req["view"]["size"] == [640, 480], req["reason"]
    # the robot's templates came down with the snapshot's camera and were drawn on it
    drawn = {t["object"]: t for t in req["templates"]}
    assert drawn["restraint"]["placed"] and drawn["ctb"]["placed"]
    assert any(0 <= u < 640 and 0 <= v < 480 for poly in drawn["restraint"]["outline"] for u, v in poly)
    assert sum(map(abs, answered["steps"])) >= 6, answered  # the 4.3 cm the marker is off, in 5 mm steps
    [(name, args)] = [(r[0], json.loads(r[1])) for r in downlink_commands(s) if r[0] == "adjust"]
    assert args["request"] == "h1" and args["object"] == "restraint", args
    assert s["operator_commands"] == 2 and s["truth"]["strap_released"], why(s)
    assert (tmp_path / "help-nudged.png").stat().st_size > 10_000


def test_an_estop_reset_by_the_operator_then_planning_that_keeps_failing_pauses_with_one_help_request(tmp_path, keys):
    # two problems in one trial, each with its own help request: a software e-stop 12 s in (the
    # operator resets it and the task goes on), then the press's plan fails five attempts, each
    # trying the straight push and the push from above (the block pauses and asks once; retry)
    s = trial(tmp_path, keys, faults=["estop_fault:at_s=12", "plan_failures:count=10"], time_limit=300.0)
    assert s["outcome"] == "success_with_help", why(s)
    assert s["help_requests"] == 2, why(s)
    assert [(d["reason"], d["action"]) for d in s["operator_decisions"]][0] == ("estop", "reset"), why(s)
    assert s["operator_decisions"][1]["action"] == "retry", why(s)
    assert s["estops"] == 1 and s["estops_cleared"] == 1, why(s)
    assert s["truth"]["estop"] is False
    # state changes come down batched: look at every change of every report
    states = downlink(s, "SELECT json_extract(c.value, '$.state') FROM downlink AS d, json_each(d.body, '$.changes') AS c "
                         "WHERE d.type='StateReport'")
    assert ("PAUSED",) in states


def test_estop_stops_the_task_safely_and_reports_the_fault(tmp_path, keys):
    # the paper's accounting: the operator aborts after the e-stop, the attempt has failed
    s = trial(tmp_path, keys, faults=["estop_fault:at_s=25"], operator_extra="estop_response: abort\n")
    assert s["outcome"] == "failed" and "e-stop" in s["failure_reason"], why(s)
    assert s["final_report"] is not None and s["final_report"]["outcome"] in ("aborted", "failed"), why(s)
    assert "estop" in str(s["final_report"]["figures"].get("reason", ""))
    [decision] = s["operator_decisions"]
    assert decision["reason"] == "estop" and decision["action"] == "abort", why(s)
    assert s["estops"] == 1 and s["estops_cleared"] == 0
    at, end = s["truth_at_estop"], s["truth"]
    assert at is not None
    for name, pose in at["objects"].items():  # nothing kept moving after the stop
        moved = max(abs(a - b) for a, b in zip(pose["position"], end["objects"][name]["position"]))
        assert moved < 0.01, (name, moved)


def test_flight_killed_mid_grasp_and_restarted_finishes_the_task_without_help(tmp_path, keys):
    # issue 13 item 6: SIGKILL once the grasp's motion has run 2 s, back 5 s later; the world
    # went on, the step memory came back from the journal, the cut motion was planned again
    s = trial(tmp_path, keys, faults=["flight_crash:step=grasp_handle,restart_after_s=5,after_s=2"], time_limit=300.0)
    (crash,) = s["flight_crashes"]
    assert crash["killed_at"] >= crash["motion_began_at"] + 2.0, crash
    assert crash["restarted_at"] >= crash["killed_at"] + 5.0, crash
    events = [r[0] for r in downlink(s, "SELECT json_extract(body, '$.name') FROM downlink WHERE type='Event'")]
    assert "restored" in events
    assert s["outcome"] == "success" and s["help_requests"] == 0, why(s)
    # nothing lost or duplicated on either side
    rows = downlink(s, "SELECT stream, seq, COUNT(*) FROM downlink GROUP BY stream, seq HAVING COUNT(*) > 1")
    assert rows == []
    statuses = downlink(s, "SELECT status FROM commands")
    assert statuses and all(st in ("accepted", "rejected") for (st,) in statuses), statuses


def test_teleop_baseline_runs_the_same_task_step_by_step(tmp_path, keys):
    # every step waits a round trip and the operator: idle mission time, here at 4x wall speed
    # (the robot's working time is the physics' either way)
    s = run_remove_ctb(link="lunar", seed=1, mode="teleop", time_limit=600.0, out=tmp_path / "teleop", keys_dir=keys,
                       operator=quick_operator(tmp_path), say=lambda text: None, clock_rate=4.0)
    assert all(k in s for k in SUMMARY_KEYS) and s["mode"] == "teleop"
    names = [st["step"] for st in s["steps"]]
    assert names[:2] == ["move_to_rack", "look"], why(s)
    assert s["operator_commands"] >= len(names) and all(st["snapshot_bytes"] > 1000 for st in s["steps"])
    assert s["outcome"] == "success", why(s)
    assert len(names) >= 9
