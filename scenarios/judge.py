"""The judge of a trial: the world's truth decides, never what the robot reports.

Success (as the issue defines it): the strap released, the bag at least :data:`MIN_BAG_OUT_M`
out of its bay and clear of the rack, held in the robot's hand and never on the floor, no
e-stop standing, all within the time limit counted from the
start of the mission on board. The outcome is ``success`` without help requests,
``success_with_help`` with some, else ``failed`` with the first reason that failed. An e-stop
the operator cleared (it asked for help: the robot cannot reset itself) is therefore at best
``success_with_help``; the paper counted its e-stop as a failed attempt because it had to
start again, which an operator model with ``estop_response: abort`` reproduces.

An inspect-rack trial (:func:`judge_inspection`) succeeds when the flight's final report says,
for every slot of the rack, whether it holds a bag as the world does (0 missed, 0 phantom), each
bag's position within :data:`INSPECT_TOLERANCE_M` of the truth, no e-stop standing, in time.
A stow-ctb or transfer-ctb trial (:func:`stow_conditions`) succeeds when the whole bag is inside
the bay of the slot it was to go to, resting on that bay's shelf on its bottom (tilted at most
:data:`STOW_MAX_TILT_DEG`), out of the robot's hand, never on the floor, no e-stop standing, in
time. Truth comes from the sim host's ``DIR/truth.json`` (harness side); :class:`TruthWatch` follows that file during the run so the
moment success first held, and any e-stop on the way, are known even if the world changes later.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flight.geometry import tilt_deg

__all__ = ["INSPECT_TOLERANCE_M", "MIN_BAG_OUT_M", "STOW_MAX_TILT_DEG", "Verdict", "bag_held", "bag_tilt_deg",
           "inspection_errors", "judge", "judge_inspection", "stow_conditions", "success_conditions", "TruthWatch",
           "read_truth"]

MIN_BAG_OUT_M = 0.3
INSPECT_TOLERANCE_M = 0.01  # a reported bag's position against the truth (issue 14: within 1 cm)
STOW_MAX_TILT_DEG = 10.0  # a stowed bag stands on its bottom: one lying on its back or side is not seated


@dataclass(frozen=True)
class Verdict:
    outcome: str  # success | success_with_help | failed
    failure_reason: str | None
    task_time_s: float | None  # mission start on board -> success first held


def read_truth(path: Path) -> dict[str, Any] | None:
    """The truth file, or None if it is missing or half-written."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def bag_held(truth: dict[str, Any] | None) -> bool:
    """The summary's ``bag_held``: in the robot's hand at the end and never on the floor."""
    return bool((truth or {}).get("bag_held")) and not (truth or {}).get("bag_dropped")


def dropped_where(truth: dict[str, Any]) -> str | None:
    """The failure reason of a bag that fell (on the floor, or out of the hand onto the robot's
    body), or None."""
    if truth.get("bag_on_floor"):
        return "the bag was dropped: it is on the floor"
    if truth.get("bag_on_robot"):
        return "the bag was dropped: it lies on the robot, out of its hand"
    if truth.get("bag_dropped"):
        return "the bag was dropped: it fell on the floor or the robot during the task"
    return None


def success_conditions(truth: dict[str, Any]) -> str | None:
    """None when the world is in the success state, else what is missing."""
    if truth.get("estop"):
        reasons = truth.get("estop_reasons") or []
        return "e-stop" + (f": {'; '.join(map(str, reasons))}" if reasons else "")
    dropped = dropped_where(truth)
    if dropped:
        return dropped
    if not truth.get("strap_released"):
        return "the strap was not released"
    out = float(truth.get("bag_out_m") or 0.0)
    if out < MIN_BAG_OUT_M:
        return f"the bag is {out:.3f} m out of the rack (needs {MIN_BAG_OUT_M} m)"
    if not truth.get("bag_clear"):
        return "the bag is not clear of the rack"
    if not truth.get("bag_held"):
        return "the bag was dropped: it is not in the robot's hand"
    return None


def stow_conditions(truth: dict[str, Any], slot: str) -> str | None:
    """None when the bag is stowed in ``slot`` (inside its bay, on its shelf, let go, never on
    the floor, no e-stop), else what is missing."""
    if truth.get("estop"):
        reasons = truth.get("estop_reasons") or []
        return "e-stop" + (f": {'; '.join(map(str, reasons))}" if reasons else "")
    dropped = dropped_where(truth)
    if dropped:
        return dropped
    bay = truth.get("bag_bay")
    if bay != slot:
        return f"the bag is not inside the bay of {slot} ({f'it is in {bay}' if bay else 'in no bay'})"
    if not truth.get("bag_on_shelf"):
        return f"the bag is not resting on {slot}'s shelf"
    if truth.get("bag_in_hand"):
        return "the bag is still in the robot's hand"
    tilt = bag_tilt_deg(truth)
    if tilt is None:
        return "the truth has no pose of the bag"
    if tilt > STOW_MAX_TILT_DEG:
        return f"the bag lies tilted {tilt:.0f} deg (on its back or side), not on its bottom (max {STOW_MAX_TILT_DEG:g})"
    return None


def bag_tilt_deg(truth: dict[str, Any]) -> float | None:
    """How far the bag's up axis leans from the vertical (deg), from its true orientation
    (``objects.ctb.quaternion``, w x y z); None when the truth has none."""
    q = ((truth.get("objects") or {}).get("ctb") or {}).get("quaternion")
    return None if q is None else tilt_deg(q)


def judge(truth: dict[str, Any] | None, *, help_requests: int, time_limit_s: float | None,
          success_at: float | None = None, estop_seen: bool = False,
          conditions: Callable[[dict[str, Any]], str | None] | None = None, started: float | None = None) -> Verdict:
    """The verdict from the final truth; ``success_at`` is the mission time success first held
    (from :class:`TruthWatch`; default: the final truth's time if it holds there);
    ``conditions``: the task's success state (default: remove-ctb's, :func:`success_conditions`);
    ``started``: when the task began on board (default: the truth's ``mission_started``)."""
    if truth is None:
        return Verdict("failed", "no truth file from the simulation", None)
    if estop_seen and help_requests == 0:  # a cleared e-stop went through the operator
        return Verdict("failed", "e-stop during the run, cleared without a help request", None)
    missing = (conditions or success_conditions)(truth)
    if missing:
        return Verdict("failed", missing, None)
    started = started if started is not None else truth.get("mission_started")
    at = success_at if success_at is not None else truth.get("t")
    task_time = (float(at) - float(started)) if started is not None and at is not None else None
    if time_limit_s is not None and (task_time is None or task_time > time_limit_s):
        when = "unknown" if task_time is None else f"{task_time:.1f} s"
        return Verdict("failed", f"time limit: success after {when} > {time_limit_s:g} s", task_time)
    return Verdict("success_with_help" if help_requests > 0 else "success", None, task_time)


def inspection_errors(findings: dict[str, Any], slot_bags: dict[str, Any], slots: list[str],
                      tolerance_m: float = INSPECT_TOLERANCE_M) -> list[str]:
    """What an inspection's table got wrong against the truth (``slot_bags``: slot -> the bag's
    true position), per slot of ``slots``: not inspected, a bag missed, a phantom, a pose off."""
    errors = []
    for slot in slots:
        row, true = findings.get(slot), slot_bags.get(slot)
        if not isinstance(row, dict):
            errors.append(f"{slot}: not inspected")
        elif row.get("bag") is None and true is not None:
            errors.append(f"{slot}: a bag missed")
        elif row.get("bag") is not None and true is None:
            errors.append(f"{slot}: a phantom bag ({row['bag']})")
        elif true is not None:
            off = math.dist(row.get("position") or [math.inf] * 3, true)
            if off > tolerance_m:
                errors.append(f"{slot}: the bag reported {off * 100:.1f} cm from where it is")
    return errors


def judge_inspection(truth: dict[str, Any] | None, final: dict[str, Any] | None, slots: list[str], *,
                     help_requests: int, time_limit_s: float | None) -> Verdict:
    """The verdict of an inspect-rack trial from the final truth and the flight's final report
    (``final``: its outcome, ``t`` and figures)."""
    if truth is None:
        return Verdict("failed", "no truth file from the simulation", None)
    if truth.get("estop"):
        return Verdict("failed", "e-stop", None)
    if final is None:
        return Verdict("failed", "no final report", None)
    if final.get("outcome") != "succeeded":
        return Verdict("failed", f"the flight's outcome: {final.get('outcome')}", None)
    errors = inspection_errors((final.get("figures") or {}).get("inspection") or {}, truth.get("slot_bags") or {}, slots)
    if errors:
        return Verdict("failed", "; ".join(errors), None)
    started = truth.get("mission_started")
    task_time = float(final["t"]) - float(started) if started is not None and final.get("t") is not None else None
    if time_limit_s is not None and (task_time is None or task_time > time_limit_s):
        return Verdict("failed", f"time limit: the report after {task_time} s > {time_limit_s:g} s", task_time)
    return Verdict("success_with_help" if help_requests > 0 else "success", None, task_time)


class TruthWatch:
    """Follows ``truth.json`` during a run: first time the success state held, e-stop seen."""

    def __init__(self, path: Path, conditions: Callable[[dict[str, Any]], str | None] | None = None) -> None:
        self.path = Path(path)
        self.conditions = conditions or success_conditions  # the task's success state
        self.last: dict[str, Any] | None = None
        self.success_at: float | None = None
        self.estop_seen = False
        self.estop_truth: dict[str, Any] | None = None  # the world when the e-stop was first seen
        self._mtime: int | None = None

    def poll(self) -> dict[str, Any] | None:
        try:
            mtime = self.path.stat().st_mtime_ns
        except OSError:
            return self.last
        if mtime == self._mtime:
            return self.last
        truth = read_truth(self.path)
        if truth is None:
            return self.last
        self._mtime = mtime
        self.last = truth
        if truth.get("estop") and not self.estop_seen:
            self.estop_seen, self.estop_truth = True, truth
        if self.success_at is None and self.conditions(truth) is None and truth.get("t") is not None:
            self.success_at = float(truth["t"])
        return truth
