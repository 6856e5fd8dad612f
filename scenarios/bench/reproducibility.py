"""``scenarios bench reproducibility``: the same seed gives the same outcome.

The paper's experiment (``scenarios/remove-ctb-paper.yaml``) is swept twice through the real
sweep engine (every trial its own ``scenarios run`` with the three processes on the accelerated
mission clock), into two fresh folders, and the two passes are compared seed by seed: outcome,
help requests, operator commands, planned faults, and how far the on-board task times differ
(the processes share one machine, so scheduling may shift a time a little; it must not change
what happened). The seeds are every seed of the file's 20 (1085..1104) that draws a fault, so
the help and the e-stop paths are covered, and the first few that draw none.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from scenarios.scenario_file import Scenario, load_scenario, trial_faults
from scenarios.sweep import run_sweep

SCENARIO = Path(__file__).resolve().parents[1] / "remove-ctb-paper.yaml"
NOMINAL_SEEDS = 3
WORKERS = 2
COMPARED = ("outcome", "help_requests", "operator_commands", "planned_faults")


def pick_seeds(scenario: Scenario, nominal: int = NOMINAL_SEEDS) -> tuple[list[int], list[int]]:
    """(seeds of the file's trials that draw a fault, the first ``nominal`` that draw none)."""
    faulted, plain = [], []
    for seed in scenario.seeds:
        (faulted if trial_faults(scenario, seed) else plain).append(seed)
    return faulted, plain[:nominal]


def compare(first: list[dict[str, Any]], second: list[dict[str, Any]]) -> dict[str, Any]:
    """Seed by seed agreement of two passes' rows (same seeds, any order)."""
    a, b = ({r["seed"]: r for r in rows} for rows in (first, second))
    seeds = sorted(a)
    if sorted(b) != seeds:
        raise ValueError(f"the passes ran different seeds: {seeds} and {sorted(b)}")
    same = {key: [s for s in seeds if a[s].get(key) == b[s].get(key)] for key in COMPARED}
    diffs = [abs(a[s]["task_time_s"] - b[s]["task_time_s"]) for s in seeds
             if a[s].get("task_time_s") is not None and b[s].get("task_time_s") is not None]
    n = len(seeds)
    return {
        "same_outcome": len(same["outcome"]),
        "same_outcome_share": len(same["outcome"]) / n if n else None,
        "same_help_requests_share": len(same["help_requests"]) / n if n else None,
        "same_operator_commands_share": len(same["operator_commands"]) / n if n else None,
        "same_planned_faults_share": len(same["planned_faults"]) / n if n else None,
        "outcomes": {str(s): [a[s]["outcome"], b[s]["outcome"]] for s in seeds},
        "differing": {str(s): [key for key in COMPARED if s not in same[key]] for s in seeds
                      if any(s not in same[key] for key in COMPARED)},
        "failure_reasons": {str(s): [a[s].get("failure_reason"), b[s].get("failure_reason")] for s in seeds
                            if "failed" in (a[s]["outcome"], b[s]["outcome"])},
        "task_time_abs_diff_s": {"median": statistics.median(diffs) if diffs else None,
                                 "max": max(diffs) if diffs else None, "compared": len(diffs)},
    }


def run(quiet: bool) -> dict[str, Any]:
    scenario = load_scenario(SCENARIO)
    faulted, plain = pick_seeds(scenario)
    seeds = faulted + plain
    if not quiet:
        print(f"{SCENARIO.name}: seeds drawing a fault {faulted}, without {plain}; two passes of "
              f"{len(seeds)} trials, {WORKERS} at a time")
    started = time.monotonic()
    passes = []
    with tempfile.TemporaryDirectory(prefix="bench-repro-") as tmp:
        for i in range(2):
            _, rows = run_sweep(scenario, Path(tmp) / f"pass{i + 1}", seeds=seeds, workers=WORKERS,
                                show_progress=not quiet)
            passes.append(rows)
    figures = {"seeds": seeds, "faulted_seeds": faulted, "nominal_seeds": plain,
               "trials_per_pass": len(seeds), **compare(*passes),
               "wall_s": round(time.monotonic() - started, 1)}
    if not quiet:
        _print(figures, passes)
    return figures


def _print(figures: dict[str, Any], passes: list[list[dict[str, Any]]]) -> None:
    from rich.console import Console
    from rich.table import Table

    def t(v: float | None, digits: int = 1) -> str:
        return "-" if v is None else f"{v:.{digits}f}"

    table = Table(title="the same seed twice: remove-ctb-paper")
    for col in ("seed", "faults", "outcome 1", "outcome 2", "help 1/2", "commands 1/2", "task time 1/2 (s)", "same"):
        table.add_column(col, justify="right")
    second = {r["seed"]: r for r in passes[1]}
    for r in passes[0]:
        o = second[r["seed"]]
        table.add_row(str(r["seed"]), ", ".join(f.split(":")[0] for f in r["planned_faults"]) or "-",
                      r["outcome"], o["outcome"], f"{r['help_requests']}/{o['help_requests']}",
                      f"{r['operator_commands']}/{o['operator_commands']}",
                      f"{t(r.get('task_time_s'))}/{t(o.get('task_time_s'))}",
                      "yes" if str(r["seed"]) not in figures["differing"] else ", ".join(figures["differing"][str(r["seed"])]))
    console = Console()
    console.print(table)
    diff = figures["task_time_abs_diff_s"]
    console.print(f"same outcome {figures['same_outcome']}/{figures['trials_per_pass']} "
                  f"({figures['same_outcome_share']:.0%}), same help requests {figures['same_help_requests_share']:.0%}; "
                  f"task time differs by {t(diff['median'], 2)} s median, {t(diff['max'], 2)} s at most; "
                  f"{figures['wall_s']:.0f} s of wall time")
