"""Sweep results: one row per trial (CSV, JSON) and the paper's table per condition (markdown).

The paper reports its 20 trials as three shares (no help, help, failed); results.md gives that
table for every condition, the figures behind it (task time, operator interactions, bytes on the
link) and, when both modes were swept, supervisory against teleoperation by one-way delay.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

__all__ = ["ConditionStats", "condition_stats", "write_rows", "markdown", "write_results", "FIRST_COLUMNS"]

OUTCOME_LABELS = {
    "success": "Succeeded with no help",
    "success_with_help": "Succeeded with help",
    "failed": "Failed",
}
FIRST_COLUMNS = ("condition", "link", "mode", "latency_s", "loss", "seed")


@dataclass
class ConditionStats:
    """The figures of one condition's trials."""

    condition: str
    link: str
    mode: str
    latency_s: float
    loss: float
    trials: int
    counts: dict[str, int]
    task_time_s: list[float] = field(default_factory=list)  # simulated, successful trials
    wall_time_s: list[float] = field(default_factory=list)  # successful trials
    operator_commands: list[float] = field(default_factory=list)
    help_requests: list[float] = field(default_factory=list)
    bytes_up: list[float] = field(default_factory=list)
    bytes_down: list[float] = field(default_factory=list)
    failure_reasons: Counter = field(default_factory=Counter)

    def share(self, outcome: str) -> float:
        return self.counts.get(outcome, 0) / self.trials if self.trials else math.nan


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def condition_stats(rows: Iterable[dict[str, Any]]) -> list[ConditionStats]:
    """Group trial rows by condition (first-seen order) and collect their figures."""
    stats: dict[str, ConditionStats] = {}
    for row in rows:
        name = row["condition"]
        if name not in stats:
            stats[name] = ConditionStats(
                condition=name, link=row.get("link", ""), mode=row.get("mode", ""),
                latency_s=float(row["latency_s"]), loss=float(row["loss"]), trials=0,
                counts={o: 0 for o in OUTCOME_LABELS},
            )
        s = stats[name]
        s.trials += 1
        outcome = row.get("outcome") if row.get("outcome") in OUTCOME_LABELS else "failed"
        s.counts[outcome] += 1
        if outcome == "failed":
            s.failure_reasons[_reason_class(row.get("failure_reason"))] += 1
        else:
            for attr, key in (("task_time_s", "sim_time_s"), ("wall_time_s", "wall_time_s")):
                if (v := _num(row.get(key))) is not None:
                    getattr(s, attr).append(v)
        for key in ("operator_commands", "help_requests", "bytes_up", "bytes_down"):
            if (v := _num(row.get(key))) is not None:
                getattr(s, key).append(v)
    return list(stats.values())


def _reason_class(reason: Any) -> str:
    """A failure reason without its variable tail (the sweep appends log lines), so equal
    causes group."""
    if not reason:
        return "(no reason given)"
    text = str(reason)
    if text.startswith("sweep: "):
        text = ": ".join(text.split(": ")[:2])
    return text[:80]


def _cell(value: Any) -> Any:
    if isinstance(value, (dict, list, tuple)):
        return json.dumps(value, sort_keys=True)
    return "" if value is None else value


def write_rows(out: Path, rows: Sequence[dict[str, Any]]) -> None:
    """results.json (a list of rows) and results.csv (nested values as JSON text)."""
    (out / "results.json").write_text(json.dumps(list(rows), indent=1, sort_keys=False))
    columns = list(FIRST_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]
    with (out / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in columns})


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def _fmt(value: float | None, unit: str = "", digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if unit == "B":
        return _fmt_bytes(value)
    return f"{value:.{digits}f}{unit}"


def _fmt_bytes(value: float) -> str:
    for unit, size in (("MB", 1e6), ("KB", 1e3)):
        if value >= size:
            return f"{value / size:.1f} {unit}"
    return f"{value:.0f} B"


def _fmt_delay(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 120 else f"{seconds:g} s"


def _spread(values: Sequence[float], unit: str = "", digits: int = 1) -> str:
    if not values:
        return "-"
    return f"{_fmt(min(values), unit, digits)} - {_fmt(max(values), unit, digits)}"


def _condition_section(s: ConditionStats, reference: dict[str, Any] | None) -> list[str]:
    lines = [f"### {s.condition}", "",
             f"{s.link}, {s.mode}; one-way delay {_fmt_delay(s.latency_s)}, loss {s.loss:.0%}; "
             f"{s.trials} trials.", ""]
    ref_head = f" {reference.get('source') or 'Reference'} |" if reference else ""
    lines += [f"| Outcome | Trials | Share |{ref_head}",
              "|---|---:|---:|" + ("---:|" if reference else "")]
    for outcome, label in OUTCOME_LABELS.items():
        ref = f" {reference[outcome]:.0%} |" if reference else ""
        lines.append(f"| {label} | {s.counts[outcome]} | {s.share(outcome):.0%} |{ref}")
    lines += ["", "| Figure | Median | Range |", "|---|---:|---:|",
              f"| Task time, simulated (successful trials) | {_fmt(_median(s.task_time_s), ' s')} | {_spread(s.task_time_s, ' s')} |",
              f"| Wall time (successful trials) | {_fmt(_median(s.wall_time_s), ' s')} | {_spread(s.wall_time_s, ' s')} |",
              f"| Operator commands per trial | {_fmt(_median(s.operator_commands), '', 0)} | {_spread(s.operator_commands, '', 0)} |",
              f"| Help requests per trial | {_fmt(_median(s.help_requests), '', 0)} | {_spread(s.help_requests, '', 0)} |",
              f"| Bytes up (ground to flight) | {_fmt(_median(s.bytes_up), 'B')} | {_spread(s.bytes_up, 'B')} |",
              f"| Bytes down (flight to ground) | {_fmt(_median(s.bytes_down), 'B')} | {_spread(s.bytes_down, 'B')} |",
              ""]
    total_interactions = sum(s.operator_commands) + sum(s.help_requests)
    lines.append(f"Operator interactions in all: {sum(s.operator_commands):.0f} commands, "
                 f"{sum(s.help_requests):.0f} help requests ({total_interactions:.0f}).")
    if s.failure_reasons:
        reasons = ", ".join(f"{r} ({n})" for r, n in s.failure_reasons.most_common())
        lines.append(f"Failure reasons: {reasons}.")
    return lines + [""]


def _overview(stats: Sequence[ConditionStats]) -> list[str]:
    lines = ["| Condition | Mode | One-way delay | Loss | Trials | No help | Help | Failed "
             "| Median task time | Median bytes up | Median bytes down |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in stats:
        lines.append(
            f"| {s.condition} | {s.mode} | {_fmt_delay(s.latency_s)} | {s.loss:.0%} | {s.trials} "
            f"| {s.share('success'):.0%} | {s.share('success_with_help'):.0%} | {s.share('failed'):.0%} "
            f"| {_fmt(_median(s.task_time_s), ' s')} | {_fmt(_median(s.bytes_up), 'B')} "
            f"| {_fmt(_median(s.bytes_down), 'B')} |")
    return lines + [""]


def _modes_table(stats: Sequence[ConditionStats]) -> list[str]:
    """Supervisory against teleop at each (link, loss, delay) where both were run."""
    by_key: dict[tuple, dict[str, ConditionStats]] = {}
    for s in stats:
        by_key.setdefault((s.link, s.loss, s.latency_s), {})[s.mode] = s
    pairs = [(k, v) for k, v in sorted(by_key.items()) if {"supervisory", "teleop"} <= set(v)]
    if not pairs:
        return []
    lines = ["## Supervisory control against teleoperation", "",
             "Medians over successful trials; bytes over all trials.", "",
             "| Link | Loss | One-way delay | Wall time sup. | Wall time teleop | Task time sup. "
             "| Task time teleop | Bytes up sup. | Bytes up teleop | Bytes down sup. | Bytes down teleop "
             "| Success sup. | Success teleop |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for (link, loss, latency), modes in pairs:
        sup, tel = modes["supervisory"], modes["teleop"]
        ok = lambda s: s.share("success") + s.share("success_with_help")  # noqa: E731
        lines.append(
            f"| {link} | {loss:.0%} | {_fmt_delay(latency)} "
            f"| {_fmt(_median(sup.wall_time_s), ' s')} | {_fmt(_median(tel.wall_time_s), ' s')} "
            f"| {_fmt(_median(sup.task_time_s), ' s')} | {_fmt(_median(tel.task_time_s), ' s')} "
            f"| {_fmt(_median(sup.bytes_up), 'B')} | {_fmt(_median(tel.bytes_up), 'B')} "
            f"| {_fmt(_median(sup.bytes_down), 'B')} | {_fmt(_median(tel.bytes_down), 'B')} "
            f"| {ok(sup):.0%} | {ok(tel):.0%} |")
    return lines + [""]


def markdown(title: str, stats: Sequence[ConditionStats], reference: dict[str, Any] | None = None,
             plots: Sequence[str] = ()) -> str:
    """results.md: an overview, the mode comparison if any, then the paper's table per condition."""
    lines = [f"# Sweep results: {title}", "", "## Overview", ""] + _overview(stats)
    lines += _modes_table(stats)
    lines += ["## Per condition", ""]
    for s in stats:
        lines += _condition_section(s, reference)
    if plots:
        lines += ["## Plots", ""] + [f"![{Path(p).stem}]({p})" for p in plots] + [""]
    return "\n".join(lines)


def write_results(out: Path, rows: Sequence[dict[str, Any]], *, title: str,
                  reference: dict[str, Any] | None = None, plots: Sequence[str] = ()) -> list[ConditionStats]:
    """Write results.json, results.csv and results.md into ``out``; returns the statistics."""
    write_rows(out, rows)
    stats = condition_stats(rows)
    (out / "results.md").write_text(markdown(title, stats, reference, plots))
    return stats
