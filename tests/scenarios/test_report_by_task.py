"""A sweep over tasks: several scenario files, the paper's table per task (a task's files pooled)
when they are of different missions, per file otherwise; each with why the robot asked for help
and where its time went. Synthetic rows as `scenarios run` writes them; no trial runs here."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

import scenarios.sweep as sweep
from scenarios.__main__ import app
from scenarios.results import condition_stats, grouping, markdown
from scenarios.scenario_file import ScenarioError, parse_scenario

PAPER = {"source": "paper", "success": 0.85, "success_with_help": 0.10, "failed": 0.05}


def _rows(scenario: str, mission: str, n: int, *, helped: int = 0, failed: int = 0, base: float = 30.0) -> list[dict]:
    """``n`` trials of one file over lunar: ``helped`` asked once for help (the restraint's template),
    ``failed`` failed; successful ones took base+i s moving, 5 s computing, 3 s waiting."""
    rows = []
    for i in range(n):
        outcome = "failed" if i < failed else "success_with_help" if i < failed + helped else "success"
        decisions = ([{"request": f"h{i}", "element": "look", "reason": "no template for restraint"}]
                     if outcome == "success_with_help" else [])
        rows.append({"scenario": scenario, "mission": mission, "condition": "lunar-supervisory", "link": "lunar",
                     "mode": "supervisory", "latency_s": 1.28, "loss": 0.0, "seed": i, "outcome": outcome,
                     "failure_reason": "e-stop: wrist overload" if outcome == "failed" else None,
                     "help_requests": len(decisions), "operator_decisions": decisions, "operator_commands": 1,
                     "sim_time_s": base + i + 8.0, "robot_time_s": base + i + 5.0, "moving_s": base + i,
                     "compute_s": 5.0, "added_time_s": 3.0, "bytes_up": 1500, "bytes_down": 4000})
    return rows


def test_a_sweep_over_tasks_gives_the_papers_table_per_task() -> None:
    rows = (_rows("remove-ctb-paper", "remove-ctb", 20, helped=2, failed=1)
            + _rows("stow-ctb", "stow-ctb", 10, failed=2, base=100.0)
            + _rows("remove-ctb-upper", "remove-ctb", 6, helped=1))
    assert grouping(rows) == "mission"
    stats = condition_stats(rows)
    assert [(s.group, s.trials) for s in stats] == [("remove-ctb", 26), ("stow-ctb", 10)]  # a task's files pooled
    remove, stow = stats
    assert remove.counts == {"success": 22, "success_with_help": 3, "failed": 1}
    assert remove.help_reasons == {"look: no template for restraint": 3}
    assert remove.scenarios == {"remove-ctb-paper", "remove-ctb-upper"} and stow.failure_reasons == {
        "e-stop: wrist overload": 2}
    text = markdown("tasks", stats, references={"remove-ctb-paper": PAPER}, kind="Task")
    assert "## Per task and condition" in text
    at_remove, at_stow = text.index("### remove-ctb\n"), text.index("### stow-ctb\n")
    assert at_remove < text.index("#### lunar-supervisory") < at_stow
    remove_part, stow_part = text[at_remove:at_stow], text[at_stow:]
    assert "| Succeeded with no help | 22 | 85% |\n" in remove_part  # pooled: no one file's reference
    assert "| look: no template for restraint | 3 |" in remove_part
    assert "| Succeeded with no help | 8 | 80% |" in stow_part and "| Failed | 2 | 20% |" in stow_part
    assert "Why the robot asked for help" not in stow_part
    # where a successful stow's time went: p10, median, p90, max of moving, computing and waiting
    assert "| Moving (motions, settling, looking) | 102.7 s | 105.5 s | 108.3 s | 109.0 s |" in stow_part
    assert "| Computing (planning, IK, perception) | 5.0 s | 5.0 s | 5.0 s | 5.0 s |" in stow_part
    assert "| Waiting (link, operator, paused block) | 3.0 s | 3.0 s | 3.0 s | 3.0 s |" in stow_part
    overview = text[text.index("## Overview"):text.index("## Per task")]
    assert "| Task | Condition |" in overview and "| stow-ctb | lunar-supervisory | supervisory |" in overview


def test_help_reasons_count_every_request_asked_not_only_those_answered() -> None:
    rows = _rows("remove-ctb-paper", "remove-ctb", 3, failed=1)
    # the failed trial asked twice; the operator answered the first, the time limit came before the second
    rows[0]["operator_decisions"] = [{"request": "h1", "element": "press", "reason": "no_plan", "action": "retry"}]
    rows[0]["help_asked"] = [{"id": "h1", "element": "press", "reason": "no_plan"},
                             {"id": "h2", "element": "press", "reason": "search_exhausted"}]
    rows[1]["help_asked"] = []
    [stats] = condition_stats(rows)
    assert stats.help_reasons == {"press: no_plan": 1, "press: search_exhausted": 1}


def test_files_of_one_task_are_reported_per_file_each_with_its_reference() -> None:
    rows = _rows("remove-ctb-paper", "remove-ctb", 20, helped=2, failed=1) + _rows("remove-ctb-upper", "remove-ctb", 4)
    assert grouping(rows) == "scenario"
    stats = condition_stats(rows)
    assert [(s.group, s.trials) for s in stats] == [("remove-ctb-paper", 20), ("remove-ctb-upper", 4)]
    text = markdown("files", stats, references={"remove-ctb-paper": PAPER, "remove-ctb-upper": None})
    assert "## Per file and condition" in text and "| File | Condition |" in text
    paper = text[text.index("### remove-ctb-paper"):text.index("### remove-ctb-upper")]
    assert "| Succeeded with no help | 17 | 85% | 85% |" in paper  # the file's own reference beside its shares
    assert "| Succeeded with no help | 4 | 100% |\n" in text[text.index("### remove-ctb-upper"):]
    one = markdown("one", condition_stats(rows[:20]))
    assert "## Per condition" in one and "| File |" not in one and "### lunar-supervisory" in one


def test_the_report_files_of_a_sweep_over_tasks(tmp_path: Path) -> None:
    rows = _rows("inspect-rack", "inspect-rack", 5, failed=1) + _rows("transfer-ctb", "transfer-ctb", 5, helped=1)
    files = sweep.write_report(tmp_path, "inspect-rack + transfer-ctb", rows)
    assert "results.md" in files and all((tmp_path / f).stat().st_size > 0 for f in files)
    md = (tmp_path / "results.md").read_text()
    assert "### inspect-rack" in md and "### transfer-ctb" in md and "| Task | Condition |" in md
    from scenarios.plots import _label, _series

    series = _series(condition_stats(rows))  # one series per task at the same delay, named by it
    assert [_label(k, list(series)) for k in series] == ["inspect-rack", "transfer-ctb"]


def test_the_sweep_cli_runs_each_file_and_reports_per_task(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    files = []
    for name, body in (("a-remove", "mission: remove-ctb\nparams: {slot: $world.bag.slot}\ntrials: 2\n"),
                       ("b-stow", "mission: stow-ctb\nparams: {slot: upper-left}\ntrials: 3\n")):
        path = tmp_path / f"{name}.yaml"
        path.write_text(body)
        files.append(path)
    ran: list[tuple[str, Path]] = []
    reported: dict = {}

    def fake_run_sweep(scenario, out, **kw):
        ran.append((scenario.name, out))
        return [], _rows(scenario.name, scenario.mission, kw.get("trials") or scenario.trials)

    monkeypatch.setattr(sweep, "run_sweep", fake_run_sweep)
    monkeypatch.setattr(sweep, "write_report", lambda out, title, rows, **kw: reported.update(
        out=out, title=title, rows=rows, **kw) or [])
    result = CliRunner().invoke(app, ["sweep", *map(str, files), "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert ran == [("a-remove", tmp_path / "o" / "a-remove"), ("b-stow", tmp_path / "o" / "b-stow")]
    assert reported["title"] == "a-remove + b-stow" and len(reported["rows"]) == 5
    assert "stow-ctb: lunar-supervisory: 3 trials" in result.output  # grouped by task

    # a file whose trials do not fit refuses the whole sweep before any trial runs
    (tmp_path / "b-stow.yaml").write_text("mission: stow-ctb\nparams: {slot: lower-middle}\ntrials: 3\n")
    ran.clear()
    result = CliRunner().invoke(app, ["sweep", *map(str, files), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and ran == []
    assert "b-stow.yaml: world.bag.slot: is lower-middle, the slot the bag is to be stowed in" in result.output


def test_two_files_of_one_name_are_refused() -> None:
    s = parse_scenario({"mission": "remove-ctb"}, default_name="same")
    with pytest.raises(ValueError, match="two scenario files share a name"):
        sweep.run_sweeps([s, s], Path("/nonexistent"))
    with pytest.raises(ScenarioError):
        parse_scenario({"mission": "stow-ctb", "params": {"slot": "nowhere"}})


def test_a_task_with_a_setup_counts_only_its_own_bytes() -> None:
    # stow-ctb's trial first runs remove-ctb: its 740 B up and 2.8 KB down are the setup's
    rows = _rows("stow-ctb", "stow-ctb", 3)
    for row in rows:
        row.update(bytes_up=2225, bytes_down=5571, task_bytes_up=1485, task_bytes_down=2771)
    old = _rows("remove-ctb-paper", "remove-ctb", 2)  # rows with the trial's bytes only
    stow, remove = condition_stats(rows + old)
    assert stow.bytes_up == [1485] * 3 and stow.bytes_down == [2771] * 3 and stow.bytes_total == [4256] * 3
    assert remove.bytes_up == [1500] * 2 and remove.bytes_down == [4000] * 2
