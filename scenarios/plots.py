"""Sweep plots (PNG): outcome shares, task time and bytes against one-way delay, and
supervisory against teleop where both modes were swept (the operator's wait and the bytes on
the link, both on log axes, and the time the link and operator add, in round trips).

Delays in a sweep often span orders of magnitude (0 s to 22 min), so the x axis is categorical:
one evenly spaced slot per swept delay, labelled with its value. A series is one (mode, link,
loss, task or file) combination.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from scenarios.results import OUTCOME_LABELS, ConditionStats

__all__ = ["write_plots"]

OUTCOME_COLOURS = {"success": "#2e7d32", "success_with_help": "#f9a825", "failed": "#c62828"}
MODE_STYLES = {"supervisory": ("#1565c0", "o", "-"), "teleop": ("#6a1b9a", "s", "--")}


def _delay_label(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 120 else f"{seconds:g} s"


Key = tuple[str, str, float, str]  # mode, link, loss, task or file


def _series(stats: Sequence[ConditionStats]) -> dict[Key, list[ConditionStats]]:
    series: dict[Key, list[ConditionStats]] = {}
    for s in stats:
        series.setdefault((s.mode, s.link, s.loss, s.group), []).append(s)
    for members in series.values():
        members.sort(key=lambda s: s.latency_s)
    return series


def _label(key: Key, keys: Sequence[Key]) -> str:
    """Name a series only by what varies between series."""
    mode, link, loss, group = key
    parts = [group] if len({k[3] for k in keys}) > 1 else []
    if len({k[0] for k in keys}) > 1 or len(keys) == 1:
        parts.append(mode)
    if len({k[1] for k in keys}) > 1:
        parts.append(link)
    if len({k[2] for k in keys}) > 1:
        parts.append(f"loss {loss:.0%}")
    return ", ".join(parts)


def _delay_axis(ax: plt.Axes, delays: Sequence[float]) -> None:
    ax.set_xticks(range(len(delays)), [_delay_label(d) for d in delays])
    ax.set_xlim(-0.6, len(delays) - 0.4)
    ax.set_xlabel("one-way delay")
    ax.grid(axis="y", alpha=0.3)


def _median_iqr(values: Sequence[float]) -> tuple[float, float, float]:
    if not values:
        return math.nan, math.nan, math.nan
    if len(values) == 1:
        return values[0], values[0], values[0]
    q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return q2, q1, q3


def _outcomes(stats: Sequence[ConditionStats], delays: list[float], path: Path) -> None:
    series = _series(stats)
    keys = list(series)
    width = max(7.0, (1.2 * len(delays) + 3) * len(keys) ** 0.8)
    fig, axes = plt.subplots(1, len(keys), figsize=(width, 4.4), squeeze=False, sharey=True)
    for ax, key in zip(axes[0], keys):
        by_delay = {s.latency_s: s for s in series[key]}
        bottom = [0.0] * len(delays)
        for outcome, label in OUTCOME_LABELS.items():
            shares = [100 * by_delay[d].share(outcome) if d in by_delay else 0.0 for d in delays]
            bars = ax.bar(range(len(delays)), shares, 0.6, bottom=bottom, label=label,
                          color=OUTCOME_COLOURS[outcome], edgecolor="white")
            for bar, share, d in zip(bars, shares, delays):
                if share >= 6 and d in by_delay:
                    n = by_delay[d].counts[outcome]
                    ax.text(bar.get_x() + bar.get_width() / 2, bar.get_y() + share / 2,
                            f"{share:.0f}%" + ("\n" if share >= 15 else " ") + f"({n})", ha="center", va="center", fontsize=8, color="white")
            bottom = [b + s for b, s in zip(bottom, shares)]
        for i, d in enumerate(delays):
            if d in by_delay:
                ax.text(i, 102, f"n={by_delay[d].trials}", ha="center", va="bottom", fontsize=8)
        _delay_axis(ax, delays)
        ax.set_ylim(0, 112)
        ax.set_title(_label(key, keys), fontsize=10)
    axes[0][0].set_ylabel("share of trials (%)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False)
    fig.suptitle("Trial outcomes against one-way delay")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _lines(ax: plt.Axes, stats: Sequence[ConditionStats], delays: list[float], attr: str,
           scale: float = 1.0, log: bool = False) -> bool:
    """Median with interquartile bars per series; returns whether anything was drawn. The y axis
    is logarithmic when ``log`` or when the medians span more than 30x."""
    series = _series(stats)
    keys = list(series)
    drawn = False
    n = len(keys)
    values: list[float] = []
    for j, key in enumerate(keys):
        colour, marker, style = MODE_STYLES.get(key[0], ("#555555", "^", ":"))
        if n > 1 and len({k[0] for k in keys}) < n:  # same mode twice: tell series apart
            colour = plt.cm.tab10(j % 10)
        xs, ys, lo, hi = [], [], [], []
        for s in series[key]:
            med, q1, q3 = _median_iqr(getattr(s, attr))
            if math.isnan(med):
                continue
            offset = (j - (n - 1) / 2) * 0.08  # keep overlapping error bars readable
            xs.append(delays.index(s.latency_s) + offset)
            ys.append(med * scale)
            values.append(med * scale)
            lo.append((med - q1) * scale)
            hi.append((q3 - med) * scale)
        if xs:
            drawn = True
            if len(xs) <= 6:  # label the medians: the reader wants the figure, not a guess
                for x, y in zip(xs, ys):
                    ax.annotate(f"{y:,.0f}" if y >= 100 else f"{y:.3g}", (x, y), textcoords="offset points", xytext=(6, 6 if j % 2 == 0 else -13),
                                fontsize=8, color=colour)
            ax.errorbar(xs, ys, yerr=[lo, hi], color=colour, marker=marker, linestyle=style,
                        capsize=4, label=_label(key, keys))
    ax.margins(y=0.15)
    positive = [v for v in values if v > 0]
    if positive and (log or max(positive) / min(positive) > 30):  # e.g. teleop at Mars delays
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    else:
        ax.set_ylim(bottom=0)
    return drawn


def _metric(stats: Sequence[ConditionStats], delays: list[float], path: Path, panels: list[tuple[str, str, str]],
            title: str, *, cols: int = 2, log: Sequence[str] = ()) -> bool:
    """One panel per (attribute, y label, subtitle); the attributes in ``log`` get a log y axis."""
    cols = min(len(panels), cols)
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.4 * cols, 4.0 * rows + 0.4), squeeze=False)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    drawn = False
    for ax, (attr, ylabel, subtitle) in zip(axes.flat, panels):
        scale = 1.0
        if attr.startswith("bytes"):  # KB once the figures are large enough to need it
            largest = max((v for s in stats for v in getattr(s, attr)), default=0.0)
            scale = 1e-3 if largest >= 2000 else 1.0
            ylabel = ylabel.replace("(KB)", "(KB)" if scale < 1 else "(bytes)")
        if _lines(ax, stats, delays, attr, scale, log=attr in log):
            drawn = True
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", color="grey")
        _delay_axis(ax, delays)
        ax.set_ylabel(ylabel)
        ax.set_title(subtitle, fontsize=10)
    fig.suptitle(title + " (median, bars: interquartile range)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def write_plots(out: Path, stats: Sequence[ConditionStats]) -> list[str]:
    """Write the PNGs into ``out``; returns their file names (relative to ``out``)."""
    if not stats:
        return []
    delays = sorted({s.latency_s for s in stats})
    names = ["outcomes_vs_delay.png", "task_time_vs_delay.png", "bytes_vs_delay.png"]
    _outcomes(stats, delays, out / names[0])
    _metric(stats, delays, out / names[1],
            [("task_time_s", "mission time, command to result (s)", "task time, successful trials"),
             ("wall_time_s", "this machine's wall time (s)", "wall time, successful trials")],
            "Task time against one-way delay")
    _metric(stats, delays, out / names[2],
            [("bytes_up", "bytes up per trial (KB)", "ground to flight"),
             ("bytes_down", "bytes down per trial (KB)", "flight to ground")],
            "Bytes on the link against one-way delay")
    if {"supervisory", "teleop"} <= {s.mode for s in stats}:
        names.append("supervisory_vs_teleop.png")
        _metric(stats, delays, out / names[-1],
                [("task_time_s", "mission time, command to result (s)", "the operator's wait"),
                 ("bytes_total", "bytes on the link per trial (KB)", "bytes, both directions"),
                 ("added_round_trips", "added time (round trips)", "added by the link and the operator")],
                "Supervisory control against teleoperation", cols=3, log=("task_time_s", "bytes_total"))
    return names
