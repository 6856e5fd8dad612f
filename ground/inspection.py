"""An inspection's table as the operator reads it: the final report's ``inspection`` figure
(slot -> what the robot found there) as rows, and as a rich table for the console."""

from __future__ import annotations

import math
from typing import Any

from rich.table import Table

__all__ = ["COLUMNS", "inspection_rows", "inspection_table"]

COLUMNS = ("slot", "bag", "x m", "y m", "z m", "yaw deg", "sightings", "window", "spread mm")


def inspection_rows(figures: dict[str, Any]) -> list[tuple[str, ...]]:
    """One row of text per slot inspected, sorted by slot; empty when the report has no table.
    A value that is not what the flight sends shows as ``?`` (the report is the flight's word)."""
    table = figures.get("inspection")
    if not isinstance(table, dict):
        return []
    rows = []
    for slot in sorted(table):
        row = table[slot] if isinstance(table[slot], dict) else {}
        bag = row.get("bag")
        if bag is None:
            rows.append((slot, "no bag seen", *("",) * (len(COLUMNS) - 2)))
            continue
        position = row.get("position")
        xyz = [_num(v, 3) for v in position] if isinstance(position, list) and len(position) == 3 else ["?"] * 3
        name = str(bag) + (f" (+{', '.join(map(str, row['others']))})" if row.get("others") else "")
        rows.append((slot, name, *xyz, _num(row.get("yaw_deg"), 1), _num(row.get("sightings"), 0),
                     _num(row.get("samples"), 0), _num(row.get("spread_mm"), 1)))
    return rows


def inspection_table(figures: dict[str, Any]) -> Table | None:
    """The rich table of :func:`inspection_rows` (None: the report has no inspection)."""
    rows = inspection_rows(figures)
    if not rows:
        return None
    table = Table(title="inspection: what each slot holds")
    for col in COLUMNS:
        table.add_column(col, justify="left" if col in ("slot", "bag") else "right")
    for row in rows:
        table.add_row(*row)
    table.caption = ("sightings: filtered poses while looking; window: the filter's samples; "
                     "spread: the farthest of them from the reported position")
    return table


def _num(value: Any, decimals: int) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return "?"
    return f"{value:.{decimals}f}"
