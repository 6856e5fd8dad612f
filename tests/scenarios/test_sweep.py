"""The sweep engine: derived profiles, the trial plan, failed and timed-out trials recorded,
resume, aggregation into the paper's table, CSV/JSON rows and plots.

Aggregation and resume use synthetic summary.json files written here (the brief's way until
`scenarios run remove-ctb` exists); failure handling uses real subprocesses that fail or hang;
the end-to-end test runs the real `scenarios run ping` once it exists.
"""

from __future__ import annotations

import csv
import os
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.__main__ import app
from scenarios.mission import added_time
from scenarios.results import condition_stats, markdown
from scenarios.scenario_file import format_fault_arg, parse_scenario, trial_faults
from scenarios.sweep import (
    SUMMARY_KEYS,
    derive_profile,
    plan_conditions,
    plan_trials,
    run_sweep,
    summary_complete,
    write_report,
)
from shared.link_profile import load_profile

ROOT = Path(__file__).resolve().parents[2]
FAIL = (sys.executable, "-c", "import sys; print('boom: no such mission'); sys.exit(3)")
HANG = (sys.executable, "-c", "import time; time.sleep(60)")
SCENARIO = {
    "mission": "ping", "link": "lunar", "trials": 3, "seed": 10, "time_limit_s": 60,
    "faults": [{"name": "estop_fault", "probability": 0.5, "params": {"at_s": 20}}],
}


def _summary(trial, outcome: str = "success", **extra) -> dict:
    """A synthetic summary.json with every contract key, as `scenarios run` writes it."""
    s = {"run_id": f"r{trial.seed}", "mission": "ping", "mode": trial.condition.mode,
         "link": trial.condition.name, "seed": trial.seed, "faults": list(trial.faults),
         "outcome": outcome, "failure_reason": "fault" if outcome == "failed" else None,
         "help_requests": int(outcome == "success_with_help"), "operator_commands": 1,
         "sim_time_s": 100.0 + trial.seed, "wall_time_s": 20.0, "bytes_up": 1000 + trial.seed,
         "bytes_down": 50000, "bytes_by_type": {"up": {"command": 300}, "down": {"report": 900}},
         "recordings": []}
    s.update(extra)
    return s


def _complete(trial, summary: dict) -> None:
    """Leave a trial as a finished `run` and the sweep's bookkeeping would."""
    trial.run_dir.mkdir(parents=True, exist_ok=True)
    (trial.run_dir / "summary.json").write_text(json.dumps(summary))
    trial.bookkeeping.write_text(json.dumps({"argv": list(trial.argv)}))


def test_derived_profile_replaces_delay_and_loss_in_both_directions(tmp_path: Path) -> None:
    path = derive_profile(ROOT / "ops/links/lunar.yaml", tmp_path / "p.yaml", latency_s=5.0, loss=0.2)
    p = load_profile(path)
    base = load_profile("lunar")
    assert (p.up.delay_s, p.down.delay_s) == (5.0, 5.0)
    assert (p.up.nominal_loss, p.down.nominal_loss) == (0.2, 0.2)
    assert p.up.bandwidth_bps == base.up.bandwidth_bps and p.down.jitter == base.down.jitter
    with pytest.raises(ValueError, match="probability"):
        derive_profile(ROOT / "ops/links/lunar.yaml", tmp_path / "q.yaml", latency_s=None, loss=2.0)
    assert not (tmp_path / "q.yaml").exists()


def test_plan_covers_every_condition_and_seed(tmp_path: Path) -> None:
    s = parse_scenario(SCENARIO)
    conds = plan_conditions(s, tmp_path, latencies=[0.5, 1338.0], losses=[0.0, 0.3],
                            modes=["supervisory", "teleop"])
    assert len(conds) == 8 and len({c.name for c in conds}) == 8
    assert {(c.latency_s, c.loss) for c in conds} == {(0.5, 0.0), (0.5, 0.3), (1338.0, 0.0), (1338.0, 0.3)}
    trials = plan_trials(s, conds, tmp_path, tmp_path / "operator.yaml", s.seeds)
    assert len(trials) == 24 and [t.seed for t in trials[:8]] == [10] * 8  # seed-major
    t = trials[0]
    argv = list(t.argv)
    assert argv[0] == "ping" and argv[argv.index("--link") + 1] == str(t.condition.profile_path)
    assert argv[argv.index("--out") + 1] == str(tmp_path.resolve() / "trials" / t.condition.name / "10")
    assert argv.count("--fault") == len(t.faults) and argv[-1] == "--json"
    # The same seed gets the same faults in every condition (common random numbers).
    assert len({trials[i].faults for i in range(8)}) == 1
    plain = plan_conditions(s, tmp_path)
    assert [(c.name, c.latency_s, c.loss) for c in plain] == [("lunar-supervisory", 1.28, 0.01)]


def test_failed_and_hung_trials_are_recorded_not_dropped(tmp_path: Path) -> None:
    s = parse_scenario({**SCENARIO, "trials": 2})
    _, rows = run_sweep(s, tmp_path / "a", command=FAIL, workers=2, show_progress=False)
    assert len(rows) == 2 and all(r["outcome"] == "failed" and r["sweep_error"] for r in rows)
    assert all("exited with code 3" in r["failure_reason"] and "boom" in r["failure_reason"] for r in rows)
    assert all(set(SUMMARY_KEYS) <= set(r) for r in rows)
    started = time.monotonic()
    _, rows = run_sweep(s, tmp_path / "b", command=HANG, timeout_s=1.0, workers=2, show_progress=False)
    assert time.monotonic() - started < 15
    assert [r["outcome"] for r in rows] == ["failed", "failed"]
    assert all("timed out after 1 s" in r["failure_reason"] for r in rows)
    book = json.loads(Path(rows[0]["trial_dir"] + ".sweep.json").read_text())
    assert "timed out" in book["error"] and book["argv"][0] == "ping"


def test_chosen_seeds_replace_the_consecutive_ones(tmp_path: Path) -> None:
    s = parse_scenario(SCENARIO)
    _, rows = run_sweep(s, tmp_path, seeds=[31, 17], command=FAIL, show_progress=False)
    assert [r["seed"] for r in rows] == [31, 17]
    assert json.loads((tmp_path / "sweep.json").read_text())["seeds"] == [31, 17]
    assert [r["planned_faults"] for r in rows] == [
        [format_fault_arg(n, p) for n, p in trial_faults(s, seed)] for seed in (31, 17)]


def test_resume_skips_complete_trials_and_reruns_the_rest(tmp_path: Path) -> None:
    s = parse_scenario(SCENARIO)
    out = tmp_path / "sweep"
    conds = plan_conditions(s, out, latencies=[1.0, 2.0])
    trials = plan_trials(s, conds, out, (out / "operator.yaml").resolve(), s.seeds)
    _complete(trials[0], _summary(trials[0]))
    _complete(trials[1], _summary(trials[1], "success_with_help"))
    broken = _summary(trials[2])
    del broken["bytes_down"]
    _complete(trials[2], broken)  # incomplete: must run again
    _complete(trials[3], _summary(trials[3]))
    trials[3].bookkeeping.write_text(json.dumps({"argv": ["ping", "--seed", "999"]}))  # other command
    done = []
    _, rows = run_sweep(s, out, latencies=[1.0, 2.0], command=FAIL, show_progress=False,
                        on_progress=lambda n, total, skipped: done.append((n, total, skipped)))
    assert [r["outcome"] for r in rows] == ["success", "success_with_help"] + ["failed"] * 4
    assert rows[0]["bytes_up"] == 1010 and rows[0]["latency_s"] == 1.0 and not rows[0]["sweep_error"]
    assert done[-1] == (4, 4, 2)
    assert (trials[2].run_dir.with_name("11.prev") / "summary.json").exists()  # kept for a look
    # Finish the rest by hand; a third pass runs nothing (the FAIL command would show).
    for t in trials[2:]:
        _complete(t, _summary(t, "failed"))
    _, rows = run_sweep(s, out, latencies=[1.0, 2.0], command=FAIL, show_progress=False)
    assert not any(r["sweep_error"] for r in rows) and [r["seed"] for r in rows] == [10, 10, 11, 11, 12, 12]


def test_a_trial_that_was_interrupted_or_could_not_start_is_run_again(tmp_path: Path) -> None:
    s = parse_scenario(SCENARIO)
    out = tmp_path / "sweep"
    trials = plan_trials(s, plan_conditions(s, out, latencies=[1.0]), out, (out / "op.yaml").resolve(), s.seeds)
    _complete(trials[0], _summary(trials[0], "failed", interrupted=True, failure_reason="interrupted: signal 15"))
    _complete(trials[1], _summary(trials[1], "failed", could_not_run=True, failure_reason="could not run: x"))
    _complete(trials[2], _summary(trials[2], "failed", failure_reason="the strap was not released"))
    assert [summary_complete(t) is not None for t in trials] == [False, False, True]


def _synthetic_rows(tmp_path: Path, modes: list[str]) -> list[dict]:
    """20 trials per condition with the paper's shares (one failed, two with help) and the figures
    as the modes give them: supervisory waits the robot's 30+i s plus one round trip and a second;
    teleop sends 9 steps, each a round trip and a 20 s look, robot 60+i s, 100x the bytes."""
    s = parse_scenario({**SCENARIO, "trials": 20, "faults": []})
    conds = plan_conditions(s, tmp_path, latencies=[1.28, 180.0], modes=modes)
    trials = plan_trials(s, conds, tmp_path, tmp_path / "op.yaml", s.seeds)
    rows = []
    for t in trials:
        i = t.seed - s.seed
        outcome = "failed" if i == 0 else "success_with_help" if i in (1, 2) else "success"
        rtt = 2 * t.condition.latency_s
        if t.condition.mode == "teleop":
            robot, added, up, down, extra = 60.0 + i, 9 * (rtt + 20.0), 2000 + i, 200000, {"steps_sent": 9}
        else:
            robot, added, up, down, extra = 30.0 + i, rtt + 1.0, 300 + i, 1700, {}
        summary = _summary(t, outcome, sim_time_s=robot + added, robot_time_s=robot, added_time_s=added,
                           added_round_trips=added / rtt, rtt_profile_s=rtt, clock_rate=rtt / 2,
                           bytes_up=up, bytes_down=down, operator_commands=extra.get("steps_sent", 1), **extra)
        rows.append({**summary, **t.condition.as_dict(), "seed": t.seed, "sweep_error": False})
    return rows


def test_added_time_counts_what_the_link_and_operator_add() -> None:
    assert added_time(401.0, 40.0, 360.0) == {"robot_time_s": 40.0, "added_time_s": 361.0,
                                              "added_round_trips": pytest.approx(361.0 / 360.0)}
    assert added_time(10.0, 9.0, 0.0)["added_round_trips"] is None  # the local link has no round trip
    assert added_time(None, 9.0, 2.0)["added_time_s"] is None
    assert added_time(50.0, None, 2.0) == {"robot_time_s": None, "added_time_s": None, "added_round_trips": None}


def test_aggregation_gives_the_papers_table(tmp_path: Path) -> None:
    rows = _synthetic_rows(tmp_path, ["supervisory"])
    stats = condition_stats(rows)
    assert [s.condition for s in stats] == ["lunar-supervisory-d1.28s", "lunar-supervisory-d180s"]
    s = stats[0]
    assert s.trials == 20 and s.counts == {"success": 17, "success_with_help": 2, "failed": 1}
    assert s.share("success") == pytest.approx(0.85)
    assert len(s.task_time_s) == 19 and sorted(s.task_time_s)[9] == pytest.approx(43.56)  # i = 1..19: median i = 10
    assert len(s.robot_time_s) == 19 and statistics.median(s.robot_time_s) == 40.0  # failed trials' times left out
    assert len(s.bytes_total) == 20 and statistics.median(s.bytes_total) == 2009.5  # bytes of every trial
    assert s.failure_reasons == {"fault": 1} and sum(s.help_requests) == 2
    text = markdown("t", stats, {"source": "paper", "success": 0.85, "success_with_help": 0.1, "failed": 0.05})
    assert "| Succeeded with no help | 17 | 85% | 85% |" in text
    assert "| Succeeded with help | 2 | 10% | 10% |" in text
    assert "| Failed | 1 | 5% | 5% |" in text
    assert "Supervisory control against teleoperation" not in text
    assert "| Robot's working time, on board | 40.0 s | 31.0 s - 49.0 s |" in text
    assert "| Added by the link and the operator | 3.6 s | 3.6 s - 3.6 s |" in text
    assert "| Added, in round trips of the link | 1.39 | 1.39 - 1.39 |" in text


def test_report_files_rows_and_plots(tmp_path: Path) -> None:
    rows = _synthetic_rows(tmp_path, ["supervisory", "teleop"])
    files = write_report(tmp_path, "both modes", rows)
    assert "supervisory_vs_teleop.png" in files
    for name in files:
        assert (tmp_path / name).stat().st_size > 0
    for name in (n for n in files if n.endswith(".png")):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data) == 80
    with (tmp_path / "results.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 80
    assert set(SUMMARY_KEYS) | {"condition", "latency_s", "loss", "seed"} <= set(table[0])
    assert json.loads(table[0]["bytes_by_type"]) == {"down": {"report": 900}, "up": {"command": 300}}
    md = (tmp_path / "results.md").read_text()
    assert "## Supervisory control against teleoperation" in md
    # time: round trip, the operator's wait, the robot's own time, the added time and its round trips
    assert "| lunar | 1% | 1.28 s | 2.56 s | 43.6 s | 273 s | 40.0 s | 70.0 s | 3.56 s (1.39 RTT) | 203 s (79.3 RTT) |" in md
    assert "| lunar | 1% | 3.0 min | 360 s | 401 s | 3490 s | 40.0 s | 70.0 s | 361 s (1.00 RTT) | 3420 s (9.50 RTT) |" in md
    # commands (teleop: steps), bytes both ways and their ratio, success; then the wall clock apart
    assert "| lunar | 1% | 3.0 min | 1 | 9 | 2.0 KB | 202.0 KB | 101x | 95% | 95% |" in md
    assert "| lunar | 1% | 3.0 min | x180 | 20.0 s | 20.0 s |" in md
    assert md.index("Time to result is what an operator") > md.index("| x180 |")


def test_cli_refuses_bad_input_with_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("mission: ping\nfaults: [{name: gremlins}]\n")
    runner = CliRunner()
    result = runner.invoke(app, ["sweep", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "faults[0].name" in result.output
    good = tmp_path / "good.yaml"
    good.write_text("mission: ping\n")
    result = runner.invoke(app, ["sweep", str(good), "--latency", "1,x", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "--latency: must be a finite number in [0, 100000], got 'x'" in result.output
    result = runner.invoke(app, ["sweep", str(good), "--mode", "remote", "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "--mode: must be one of supervisory, teleop, got 'remote'" in result.output


def _run_exists() -> bool:
    proc = subprocess.run([sys.executable, "-m", "scenarios", "run", "--help"], cwd=ROOT, check=False,
                          capture_output=True, text=True, timeout=60)
    return proc.returncode == 0


@pytest.mark.slow
def test_ping_sweep_end_to_end_and_resume(tmp_path: Path) -> None:
    if not _run_exists():
        pytest.skip("`scenarios run` does not exist yet (issue 2/7)")
    scenario = tmp_path / "ping.yaml"
    scenario.write_text("mission: ping\nlink: local\ntrials: 2\nseed: 1\ntime_limit_s: 60\n")
    out = tmp_path / "out"
    runner = CliRunner()
    result = runner.invoke(app, ["sweep", str(scenario), "--latency", "0,0.5", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = json.loads((out / "results.json").read_text())
    assert len(rows) == 4
    assert all(r["outcome"] == "success" for r in rows), [r["failure_reason"] for r in rows]
    assert {r["latency_s"] for r in rows} == {0.0, 0.5}
    stamp = {r["trial_dir"]: Path(r["trial_dir"], "summary.json").stat().st_mtime for r in rows}
    result = runner.invoke(app, ["sweep", str(scenario), "--latency", "0,0.5", "--out", str(out)])
    assert result.exit_code == 0
    assert all(Path(d, "summary.json").stat().st_mtime == m for d, m in stamp.items())


def test_sigterm_stops_the_sweep_and_its_running_trials(tmp_path: Path) -> None:
    pids = tmp_path / "pids"
    pids.mkdir()
    # each trial starts a child of its own that takes 2 s to stop on SIGTERM (a flight closing
    # its store and its key's lock): the sweep ends only once it is gone too
    slow = ("import signal, sys, time; signal.signal(signal.SIGTERM, lambda *a: (time.sleep(2), sys.exit(0))); "
            "time.sleep(120)")
    hang = (sys.executable, "-c",
            f"import os, subprocess, sys, time; c = subprocess.Popen([sys.executable, '-c', {slow!r}]); "
            f"[open({str(pids)!r} + f'/{{p}}', 'w').close() for p in (os.getpid(), c.pid)]; time.sleep(120)")
    code = ("import sys; from pathlib import Path; from scenarios.scenario_file import parse_scenario; "
            "from scenarios.sweep import run_sweep; "
            f"run_sweep(parse_scenario({dict(SCENARIO, trials=2)!r}), Path({str(tmp_path / 'out')!r}), "
            f"command={hang!r}, workers=2, show_progress=False)")
    sweep = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while len(list(pids.iterdir())) < 4 and time.monotonic() < deadline:
            time.sleep(0.1)
        trials = [int(p.name) for p in pids.iterdir()]
        assert len(trials) == 4
        time.sleep(0.5)  # the children's handlers are in place
        sweep.terminate()
        assert sweep.wait(timeout=30) != 0
        assert not any(_alive(pid) for pid in trials), trials  # gone when the sweep ends
    finally:
        sweep.kill()
        for p in pids.iterdir():
            if _alive(int(p.name)):
                os.kill(int(p.name), 9)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
