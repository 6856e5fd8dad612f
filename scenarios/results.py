"""Sweep results: one row per trial (CSV, JSON) and the paper's table per task and condition (markdown).

The paper reports its 20 trials as three shares (no help, help, failed); results.md gives that
table for every condition, the figures behind it (time to result, the robot's own working time and
what the link and operator add to it, its split into moving, computing and waiting, operator
interactions, why the robot asked for help, bytes on the link) and, when both modes were swept,
supervisory against teleoperation by one-way delay. A sweep over several tasks (scenario files of
different missions) groups the conditions by task, pooling a task's files; otherwise by file.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["FIRST_COLUMNS", "ConditionStats", "condition_stats", "grouping", "markdown", "write_results", "write_rows"]

OUTCOME_LABELS = {
    "success": "Succeeded with no help",
    "success_with_help": "Succeeded with help",
    "failed": "Failed",
}
FIRST_COLUMNS = ("scenario", "mission", "condition", "link", "mode", "latency_s", "loss", "seed", "params")


@dataclass
class ConditionStats:
    """The figures of one condition's trials (of one task or file: ``group``)."""

    condition: str
    link: str
    mode: str
    latency_s: float
    loss: float
    trials: int
    counts: dict[str, int]
    # successful trials, mission clock: command issued -> result seen on the ground (the
    # operator's wait), the robot's own working time on board, and the difference
    task_time_s: list[float] = field(default_factory=list)
    robot_time_s: list[float] = field(default_factory=list)
    added_time_s: list[float] = field(default_factory=list)
    added_round_trips: list[float] = field(default_factory=list)
    moving_s: list[float] = field(default_factory=list)  # the robot's working time less its computing
    compute_s: list[float] = field(default_factory=list)  # its planning, IK and perception
    wall_time_s: list[float] = field(default_factory=list)  # successful trials, this machine
    clock_rate: list[float] = field(default_factory=list)
    rtt_s: list[float] = field(default_factory=list)  # the profile's round trip
    operator_commands: list[float] = field(default_factory=list)
    steps: list[float] = field(default_factory=list)  # teleop: step commands sent
    help_requests: list[float] = field(default_factory=list)
    bytes_up: list[float] = field(default_factory=list)
    bytes_down: list[float] = field(default_factory=list)
    bytes_total: list[float] = field(default_factory=list)  # trials with both directions counted
    failure_reasons: Counter = field(default_factory=Counter)
    help_reasons: Counter = field(default_factory=Counter)  # "element: reason" of each help request, answered or not
    group: str = ""  # the task (a sweep over tasks) or the scenario file the trials are of
    scenarios: set[str] = field(default_factory=set)  # the scenario files the trials came from

    def share(self, outcome: str) -> float:
        return self.counts.get(outcome, 0) / self.trials if self.trials else math.nan


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def grouping(rows: Iterable[dict[str, Any]]) -> str:
    """How the report groups its conditions: ``mission`` when the rows mix tasks, else ``scenario``."""
    return "mission" if len({row.get("mission") for row in rows}) > 1 else "scenario"


def condition_stats(rows: Sequence[dict[str, Any]]) -> list[ConditionStats]:
    """Group trial rows by task or file (:func:`grouping`) and condition, first-seen order, and
    collect their figures."""
    by = grouping(rows)
    stats: dict[tuple[str, str], ConditionStats] = {}
    for row in rows:
        key = (str(row.get(by) or ""), row["condition"])
        if key not in stats:
            stats[key] = ConditionStats(
                condition=row["condition"], link=row.get("link", ""), mode=row.get("mode", ""),
                latency_s=float(row["latency_s"]), loss=float(row["loss"]), trials=0,
                counts={o: 0 for o in OUTCOME_LABELS}, group=key[0],
            )
        s = stats[key]
        s.trials += 1
        if row.get("scenario"):
            s.scenarios.add(str(row["scenario"]))
        for request in _help_asked(row):
            s.help_reasons[_reason_class(f"{request.get('element') or '?'}: {request['reason']}")] += 1
        outcome = row.get("outcome") if row.get("outcome") in OUTCOME_LABELS else "failed"
        s.counts[outcome] += 1
        if outcome == "failed":
            s.failure_reasons[_reason_class(row.get("failure_reason"))] += 1
        else:
            for attr, key in _SUCCESS_FIGURES:
                if (v := _num(row.get(key))) is not None:
                    getattr(s, attr).append(v)
        for attr, key in _TRIAL_FIGURES:
            if (v := _num(row.get(key))) is not None:
                getattr(s, attr).append(v)
        up, down = _num(_task_bytes(row, "up")), _num(_task_bytes(row, "down"))
        for series, v in ((s.bytes_up, up), (s.bytes_down, down)):
            if v is not None:
                series.append(v)
        if up is not None and down is not None:
            s.bytes_total.append(up + down)
    return list(stats.values())


def _task_bytes(row: dict[str, Any], direction: str) -> Any:
    """The task's own link bytes one way: a setup command's (stow-ctb's remove-ctb) taken off;
    a row written before they were kept apart has only the trial's."""
    own = row.get(f"task_bytes_{direction}")
    return own if own is not None else row.get(f"bytes_{direction}")


def _help_asked(row: dict[str, Any]) -> list[dict[str, Any]]:
    """The trial's help requests with a reason: every one the ground received (``help_asked``),
    or, in a summary written before it was kept, the ones the operator answered."""
    asked = row.get("help_asked")
    if asked is None:
        asked = row.get("operator_decisions") or []
    return [r for r in asked if isinstance(r, dict) and r.get("reason")]


# (ConditionStats list, row key): times only from successful trials (a failed trial's time says
# when it stopped, not how long the task takes); counts and bytes from every trial
_SUCCESS_FIGURES = (("task_time_s", "sim_time_s"), ("robot_time_s", "robot_time_s"),
                    ("added_time_s", "added_time_s"), ("added_round_trips", "added_round_trips"),
                    ("wall_time_s", "wall_time_s"), ("moving_s", "moving_s"), ("compute_s", "compute_s"))
_TRIAL_FIGURES = (("operator_commands", "operator_commands"), ("steps", "steps_sent"),
                  ("help_requests", "help_requests"), ("clock_rate", "clock_rate"), ("rtt_s", "rtt_profile_s"))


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


def _condition_section(s: ConditionStats, reference: dict[str, Any] | None, level: str = "###") -> list[str]:
    lines = [f"{level} {s.condition}", "",
             (f"{s.link}, {s.mode}; one-way delay {_fmt_delay(s.latency_s)}, loss {s.loss:.0%}; "
              f"{s.trials} trials."), ""]
    ref_head = f" {reference.get('source') or 'Reference'} |" if reference else ""
    lines += [f"| Outcome | Trials | Share |{ref_head}",
              "|---|---:|---:|" + ("---:|" if reference else "")]
    for outcome, label in OUTCOME_LABELS.items():
        ref = f" {reference[outcome]:.0%} |" if reference else ""
        lines.append(f"| {label} | {s.counts[outcome]} | {s.share(outcome):.0%} |{ref}")
    if s.help_reasons:
        lines += ["", "| Why the robot asked for help | Requests |", "|---|---:|"]
        lines += [f"| {reason} | {n} |" for reason, n in s.help_reasons.most_common()]
    lines += ["", "| Figure | Median | Range |", "|---|---:|---:|",
              f"| Task time, simulated: command to result on the ground (successful trials) | {_fmt(_median(s.task_time_s), ' s')} | {_spread(s.task_time_s, ' s')} |",
              f"| Robot's working time, on board | {_fmt(_median(s.robot_time_s), ' s')} | {_spread(s.robot_time_s, ' s')} |",
              f"| Added by the link and the operator | {_fmt(_median(s.added_time_s), ' s')} | {_spread(s.added_time_s, ' s')} |",
              f"| Added, in round trips of the link | {_fmt(_median(s.added_round_trips), '', 2)} | {_spread(s.added_round_trips, '', 2)} |",
              f"| Wall time (successful trials) | {_fmt(_median(s.wall_time_s), ' s')} | {_spread(s.wall_time_s, ' s')} |",
              f"| Operator commands per trial | {_fmt(_median(s.operator_commands), '', 0)} | {_spread(s.operator_commands, '', 0)} |",
              f"| Help requests per trial | {_fmt(_median(s.help_requests), '', 0)} | {_spread(s.help_requests, '', 0)} |",
              f"| Bytes up (ground to flight) | {_fmt(_median(s.bytes_up), 'B')} | {_spread(s.bytes_up, 'B')} |",
              f"| Bytes down (flight to ground) | {_fmt(_median(s.bytes_down), 'B')} | {_spread(s.bytes_down, 'B')} |",
              ""]
    lines += _time_split(s)
    total_interactions = sum(s.operator_commands) + sum(s.help_requests)
    lines.append(f"Operator interactions in all: {sum(s.operator_commands):.0f} commands, "
                 f"{sum(s.help_requests):.0f} help requests ({total_interactions:.0f}).")
    if s.failure_reasons:
        reasons = ", ".join(f"{r} ({n})" for r, n in s.failure_reasons.most_common())
        lines.append(f"Failure reasons: {reasons}.")
    return lines + [""]


def _percentiles(values: Sequence[float]) -> str:
    if not values:
        return "- | - | - | -"
    p10, p50, p90 = (float(v) for v in np.percentile(values, [10, 50, 90]))
    return f"{p10:.1f} s | {p50:.1f} s | {p90:.1f} s | {max(values):.1f} s"


def _time_split(s: ConditionStats) -> list[str]:
    """Where a successful trial's time went: the robot moving, the robot computing, and waiting
    (for the link, the operator, a paused block)."""
    if not s.task_time_s:
        return []
    return ["| Successful trials' time | p10 | median | p90 | max |", "|---|---:|---:|---:|---:|",
            f"| Task time (command to result on the ground) | {_percentiles(s.task_time_s)} |",
            f"| Moving (motions, settling, looking) | {_percentiles(s.moving_s)} |",
            f"| Computing (planning, IK, perception) | {_percentiles(s.compute_s)} |",
            f"| Waiting (link, operator, paused block) | {_percentiles(s.added_time_s)} |", ""]


def _groups(stats: Sequence[ConditionStats]) -> list[str]:
    return list(dict.fromkeys(s.group for s in stats))


def _overview(stats: Sequence[ConditionStats], kind: str) -> list[str]:
    grouped = len(_groups(stats)) > 1
    lines = [(f"|{f' {kind} |' if grouped else ''} Condition | Mode | One-way delay | Loss | Trials | No help | Help "
              "| Failed | Median task time | Median bytes up | Median bytes down |"),
             "|" + ("---|" if grouped else "") + "---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in stats:
        lines.append(
            f"|{f' {s.group} |' if grouped else ''} {s.condition} | {s.mode} | {_fmt_delay(s.latency_s)} | {s.loss:.0%} | {s.trials} "
            f"| {s.share('success'):.0%} | {s.share('success_with_help'):.0%} | {s.share('failed'):.0%} "
            f"| {_fmt(_median(s.task_time_s), ' s')} | {_fmt(_median(s.bytes_up), 'B')} "
            f"| {_fmt(_median(s.bytes_down), 'B')} |")
    return lines + [""]


_MODES_NOTE = (
    "Time to result is what an operator on this link waits, on the mission clock: from the command's "
    "issue on the ground until its result is seen there (teleop: the last step's). The robot's working "
    "time is its own time on board (teleop: the sum of its steps); the added time is the rest, the delay "
    "and the operator's looks, also counted in round trips of the link. Wall time is this machine's: "
    "the mission clock ran faster than real time (the clock rate), so it measures the test bench, not "
    "the operator's wait.")


def _fmt_s(seconds: float | None, hours: bool = True) -> str:
    """Seconds with the digits that matter at their size (2.56 s, 35.1 s, 2753 s), and, with
    ``hours``, hours beside them once they are long (teleoperation at Mars delays)."""
    if seconds is None:
        return "-"
    digits = 2 if abs(seconds) < 10 else 1 if abs(seconds) < 100 else 0
    text = f"{seconds:.{digits}f} s"
    return text + f" ({seconds / 3600:.1f} h)" if hours and abs(seconds) >= 7200 else text


def _fmt_rate(rate: float | None) -> str:
    if rate is None:
        return "-"
    return f"x{rate:.0f}" if rate >= 100 else f"x{rate:.3g}"


def _added(s: ConditionStats) -> str:
    added, trips = _median(s.added_time_s), _median(s.added_round_trips)
    return _fmt_s(added, hours=False) + (f" ({trips:.{2 if trips < 10 else 1}f} RTT)" if trips is not None else "")


def _succeeded(s: ConditionStats) -> float:
    return s.share("success") + s.share("success_with_help")


def _where(key: tuple[str, str, float, float], grouped: bool) -> str:
    group, link, loss, latency = key
    return (f"| {group} " if grouped else "") + f"| {link} | {loss:.0%} | {_fmt_delay(latency)} "


def _ratio(numerator: float | None, denominator: float | None) -> str:
    return f"{numerator / denominator:.0f}x" if numerator is not None and denominator else "-"


def _modes_table(stats: Sequence[ConditionStats], kind: str) -> list[str]:
    """Supervisory against teleop at each (task or file, link, loss, delay) where both were run:
    what the operator waits and what the link carries, then, apart, this machine's wall time."""
    by_key: dict[tuple, dict[str, ConditionStats]] = {}
    for s in stats:
        by_key.setdefault((s.group, s.link, s.loss, s.latency_s), {})[s.mode] = s
    pairs = [(k, v["supervisory"], v["teleop"]) for k, v in sorted(by_key.items())
             if {"supervisory", "teleop"} <= set(v)]
    if not pairs:
        return []
    grouped = len({k[0] for k, _, _ in pairs}) > 1
    head, rule = (f"| {kind} ", "|---") if grouped else ("", "")
    lines = ["## Supervisory control against teleoperation", "",
             "Time on the mission clock (medians over successful trials):", "",
             (head + "| Link | Loss | One-way delay | Round trip | Time to result, sup. | Time to result, teleop "
              "| Robot working, sup. | Robot working, teleop | Added, sup. | Added, teleop |"),
             rule + "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, sup, tel in pairs:
        lines.append(
            _where(key, grouped) + f"| {_fmt_s(_median(sup.rtt_s or tel.rtt_s))} "
            f"| {_fmt_s(_median(sup.task_time_s))} | {_fmt_s(_median(tel.task_time_s))} "
            f"| {_fmt_s(_median(sup.robot_time_s))} | {_fmt_s(_median(tel.robot_time_s))} "
            f"| {_added(sup)} | {_added(tel)} |")
    lines += ["", "Operator commands and bytes on the link, both directions (medians over all trials):", "",
              (head + "| Link | Loss | One-way delay | Commands, sup. | Steps, teleop | Bytes, sup. | Bytes, teleop "
               "| Bytes teleop / sup. | Success, sup. | Success, teleop |"),
              rule + "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, sup, tel in pairs:
        sup_bytes, tel_bytes = _median(sup.bytes_total), _median(tel.bytes_total)
        lines.append(
            _where(key, grouped) + f"| {_fmt(_median(sup.operator_commands), '', 0)} "
            f"| {_fmt(_median(tel.steps), '', 0)} | {_fmt(sup_bytes, 'B')} | {_fmt(tel_bytes, 'B')} "
            f"| {_ratio(tel_bytes, sup_bytes)} | {_succeeded(sup):.0%} | {_succeeded(tel):.0%} |")
    lines += ["", ("This machine's wall time on the accelerated mission clock (not what an operator waits; "
                   "medians over successful trials):"), "",
              head + "| Link | Loss | One-way delay | Clock rate | Wall time, sup. | Wall time, teleop |",
              rule + "|---|---:|---:|---:|---:|---:|"]
    for key, sup, tel in pairs:
        lines.append(
            _where(key, grouped) + f"| {_fmt_rate(_median(sup.clock_rate or tel.clock_rate))} "
            f"| {_fmt_s(_median(sup.wall_time_s))} | {_fmt_s(_median(tel.wall_time_s))} |")
    lines += ["", _MODES_NOTE, ""]
    return lines


def markdown(title: str, stats: Sequence[ConditionStats], reference: dict[str, Any] | None = None,
             plots: Sequence[str] = (), *, references: dict[str, dict[str, Any] | None] | None = None,
             kind: str = "File") -> str:
    """results.md: an overview, the mode comparison if any, then the paper's table per condition,
    under its task or file (``kind``) when there are several. A condition's reference figures
    are its scenario file's (``references``, by file name) when its trials are of one file,
    else ``reference``."""
    groups = _groups(stats)
    lines = [f"# Sweep results: {title}", "", "## Overview", ""] + _overview(stats, kind)
    lines += _modes_table(stats, kind)
    lines += [f"## Per {kind.lower()} and condition" if len(groups) > 1 else "## Per condition", ""]
    for group in groups:
        if len(groups) > 1:
            lines += [f"### {group}", ""]
        for s in (s for s in stats if s.group == group):
            ref = (references or {}).get(next(iter(s.scenarios))) if len(s.scenarios) == 1 else None
            lines += _condition_section(s, ref or reference, "####" if len(groups) > 1 else "###")
    if plots:
        lines += ["## Plots", ""] + [f"![{Path(p).stem}]({p})" for p in plots] + [""]
    return "\n".join(lines)


def write_results(out: Path, rows: Sequence[dict[str, Any]], *, title: str,
                  reference: dict[str, Any] | None = None, plots: Sequence[str] = (),
                  references: dict[str, dict[str, Any] | None] | None = None) -> list[ConditionStats]:
    """Write results.json, results.csv and results.md into ``out``; returns the statistics."""
    write_rows(out, rows)
    stats = condition_stats(rows)
    kind = "Task" if grouping(rows) == "mission" else "File"
    (out / "results.md").write_text(markdown(title, stats, reference, plots, references=references, kind=kind))
    return stats
