"""The scripted operator: answers help requests as a person at the ground console would.

It sees what came down (the help request's reason, step, what the robot tried, the estimates it
used, the snapshot) and answers after a modelled response time (the scenario's operator
parameters). Where it must judge a correction -- the robot's template of an object is off, as
a person sees by comparing the snapshot with the template overlay -- it is given the object's
true position only through a person's error (a few mm, seeded), and sends ``adjust`` with the
offset that moves the template onto the object, answering the request. An object perception
found no template for (its marker hidden) that the snapshot shows gets ``place``: the template
put where the person sees the object (the true pose through the same error; its orientation
read to the nearest degree). A check whose object has the operator's template (perception
never saw it) asks whether it moved: the person compares the snapshot with the reference and
answers ``skip`` (it moved) or ``retry`` (it did not: the step is tried again). Planning or execution
trouble without a visible template error gets ``retry`` (a few times); an e-stop gets the model's
``estop_response`` (``reset``: the faults are cleared and the robot goes on; ``abort``: the
paper's accounting, where an e-stop ended the attempt); another fault gets ``abort`` of the whole
mission, and so does a bag the robot says is heavier than one arm may carry (left for the crew).
An answer the robot refuses (a reset while the fault's cause persists) is answered again after
another response time. Every answer goes through the same
:class:`ground.console.Console` methods as the CLI.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ground.console import Console
from ground.help import HelpInfo
from scenarios.scenario_file import OperatorModel, ResponseTime
from shared.clock import Clock
from shared.operator_vocabulary import MAX_OFFSET_M, MAX_PLACE_M, OVER_PAYLOAD, Action

__all__ = ["Decision", "ScriptedOperator", "decide", "draw_response_time", "NOTICE_M", "MAX_RETRIES", "JUDGED_STEPS"]

NOTICE_M = 0.008  # a template this far off its object is visible in the snapshot
# Steps where a person can judge a template against its object in the snapshot: the buckle
# press (and its check) acts on a restraint that has not moved yet. Later steps move the bag, so
# "template vs object" there is the motion itself, not an error to correct.
JUDGED_STEPS = ("press_buckle",)
MAX_RETRIES = 2  # retries of one step before the operator gives up on it
_FAULT_WORDS = ("estop", "e-stop", "fault", "unexpected_force")


@dataclass(frozen=True)
class Decision:
    action: Action  # adjust | place | skip | retry | reset | abort
    params: dict[str, Any]
    why: str


def draw_response_time(rt: ResponseTime, rng: np.random.Generator) -> float:
    """Seconds until the operator answers (never below zero)."""
    p = rt.params
    if rt.distribution == "fixed":
        value = p["value"]
    elif rt.distribution == "uniform":
        value = rng.uniform(p["low"], p["high"])
    elif rt.distribution == "normal":
        value = rng.normal(p["mean"], p["std"])
    elif rt.distribution == "lognormal":
        value = p["median"] * math.exp(p["sigma"] * rng.standard_normal())
    else:
        raise ValueError(f"unknown response time distribution {rt.distribution!r}")
    return max(0.0, float(value))


def _is_fault(h: HelpInfo) -> bool:
    text = f"{h.reason} {h.context.get('reason', '')} {h.context.get('tried', '')}".lower()
    return any(w in text for w in _FAULT_WORDS)


def decide(h: HelpInfo, truth: dict[str, Any] | None, *, offsets: dict[str, np.ndarray], retries: int,
           error: np.ndarray, interactions: int, max_interactions: int, estop_response: str = Action.RESET.value) -> Decision:
    """What the operator does about one help request.

    ``offsets`` are the template offsets this operator has set so far (the estimates the robot
    used already include them), ``error`` the person's error for this judgement (m, per axis),
    ``retries`` how often this step has been retried on the operator's word."""
    if interactions >= max_interactions:
        return Decision(Action.ABORT, {}, f"{interactions} interactions already; the operator stops the mission")
    if h.reason == "estop" and estop_response in h.responses:
        faults = ", ".join(map(str, h.context.get("faults") or [])) or "e-stop"
        return Decision(Action(estop_response), {}, f"e-stop ({faults}): {estop_response}")
    if _is_fault(h):
        return Decision(Action.ABORT, {}, f"fault: {h.reason}")
    if OVER_PAYLOAD in h.reason:
        return Decision(Action.ABORT, {}, "the bag is heavier than one arm may carry: left on its shelf for the crew")
    if isinstance(h.context.get("unobserved"), str) and Action.SKIP in h.responses and h.jpeg_path is not None:
        moved = _moved(h, truth)
        if moved is not None and moved >= float(h.context.get("min_move_m") or 0.0):
            return Decision(Action.SKIP, {}, f"{h.context['unobserved']} moved {moved * 100:.1f} cm in the snapshot: go on")
        if moved is not None and Action.RETRY in h.responses and retries < MAX_RETRIES:
            return Decision(Action.RETRY, {}, f"{h.context['unobserved']} still in place: retry {retries + 1} of {MAX_RETRIES}")
    placement = _placement(h, truth, error) if Action.PLACE in h.responses and h.jpeg_path is not None else None
    if placement is not None:
        return Decision(Action.PLACE, placement, f"{placement['object']} in the snapshot with no template: placed")
    judged = any(part in JUDGED_STEPS for part in h.element.split("."))
    correction = _correction(h, truth, offsets, error) if Action.ADJUST in h.responses and judged else None
    if correction is not None:
        obj, offset, seen = correction
        if float(np.linalg.norm(offset)) > MAX_OFFSET_M:
            return Decision(Action.ABORT, {}, f"{obj} template {seen * 1000:.0f} mm off: too far to correct by offset")
        params = {"object": obj, **dict(zip(("dx", "dy", "dz"), (round(float(v), 4) for v in offset)))}
        return Decision(Action.ADJUST, params, f"{obj} template {seen * 1000:.0f} mm off its object")
    if Action.RETRY in h.responses and retries < MAX_RETRIES:
        return Decision(Action.RETRY, {}, f"{h.reason}: retry {retries + 1} of {MAX_RETRIES}")
    return Decision(Action.ABORT, {}, f"{h.reason}: nothing left to try")


def _true(truth: dict[str, Any] | None, obj: Any) -> Any:
    """The harness's true pose of ``obj`` (what the person sees in the snapshot), or None."""
    return ((truth or {}).get("objects") or {}).get(obj)


def _moved(h: HelpInfo, truth: dict[str, Any] | None) -> float | None:
    """How far the unobserved object is from the check's reference, as the snapshot shows it."""
    obj = h.context.get("unobserved")
    ref = h.estimates.get(obj) if isinstance(obj, str) else None
    true = _true(truth, obj)
    try:
        return float(np.linalg.norm(np.asarray(true["position"], dtype=float) - np.asarray(ref["position"], dtype=float)))
    except (KeyError, TypeError, ValueError):
        return None


def _placement(h: HelpInfo, truth: dict[str, Any] | None, error: np.ndarray) -> dict[str, Any] | None:
    """The ``place`` params for the first missing object the person can see, or None."""
    missing = h.context.get("missing")
    for obj in missing if isinstance(missing, list) else []:
        true = _true(truth, obj)
        try:
            position = np.asarray(true["position"], dtype=float) + error
            w, x, y, z = (float(v) for v in true["quaternion"])
        except (KeyError, TypeError, ValueError):
            continue
        if position.shape != (3,) or float(np.linalg.norm(position)) > MAX_PLACE_M:
            continue
        rpy = Rotation.from_quat([x, y, z, w]).as_euler("xyz", degrees=True)
        return {"object": obj, "position": [round(float(v), 4) for v in position],
                "rpy_deg": [float(round(v)) for v in rpy]}
    return None


def _correction(h: HelpInfo, truth: dict[str, Any] | None, offsets: dict[str, np.ndarray],
                error: np.ndarray) -> tuple[str, np.ndarray, float] | None:
    """(object, new offset, discrepancy seen) for the estimate furthest off its object, if a
    person would notice it."""
    if not truth:
        return None
    best = None
    for obj, est in h.estimates.items():
        true = _true(truth, obj)
        if not isinstance(est, dict) or not isinstance(true, dict):
            continue
        try:
            e = np.asarray(est["position"], dtype=float)
            t = np.asarray(true["position"], dtype=float)
        except (KeyError, TypeError, ValueError):
            continue
        if e.shape != (3,) or t.shape != (3,):
            continue
        seen = t - e + error  # what the person reads off the snapshot
        if float(np.linalg.norm(seen)) >= NOTICE_M and (best is None or np.linalg.norm(seen) > np.linalg.norm(best[2])):
            best = (obj, offsets.get(obj, np.zeros(3)) + seen, seen)
    return None if best is None else (best[0], best[1], float(np.linalg.norm(best[2])))


@dataclass
class ScriptedOperator:
    """Plays the operator over a Console during a run (the runner calls :meth:`poll`)."""

    console: Console
    model: OperatorModel
    clock: Clock
    truth: Callable[[], dict[str, Any] | None]  # the harness's truth (used only through a person's error)
    seed: int = 0
    say: Callable[[str], None] = lambda text: None
    interactions: int = 0
    decisions: list[dict[str, Any]] = field(default_factory=list)
    _due: dict[str, float] = field(default_factory=dict)
    _offsets: dict[str, np.ndarray] = field(default_factory=dict)
    _retries: dict[str, int] = field(default_factory=dict)
    _stopped: set[str] = field(default_factory=set)  # requests answered by aborting the whole mission

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng([self.seed, 0x0BE7A70B])

    def poll(self) -> list[str]:
        """Answer the pending help requests whose response time has passed; returns the ids sent."""
        sent = []
        now = self.clock.now()
        for h in self.console.help_requests():
            if h.id in self._stopped:
                continue
            refused = [a for a in h.answers if a["status"] in ("rejected", "expired")]
            since = h.received_at if not refused else now  # a refused answer: look again, answer again
            due = self._due.setdefault(f"{h.id}/{len(refused)}",
                                       since + draw_response_time(self.model.response_time_s, self.rng))
            if now < due:
                continue
            error = self.rng.normal(0.0, self.model.correction_error_mm / 1000.0, 3)
            d = decide(h, self.truth(), offsets=self._offsets, retries=self._retries.get(h.element, 0), error=error,
                       interactions=self.interactions, max_interactions=self.model.max_interactions,
                       estop_response=self.model.estop_response)
            cid = self._send(h, d)
            self.interactions += 1
            self.decisions.append({"request": h.id, "element": h.element, "reason": h.reason, "action": d.action,
                                   "params": d.params, "why": d.why, "command_id": cid, "t": now,
                                   "waited_s": now - h.received_at})
            self.say(f"operator: {h.id} ({h.element}: {h.reason}) -> {d.action} {d.params or ''} [{d.why}]")
            sent.append(cid)
        return sent

    def _send(self, h: HelpInfo, d: Decision) -> str:
        if d.action == Action.ADJUST:
            p = dict(d.params)
            obj = p.pop("object")
            cid = self.console.adjust(obj, request=h.id, **p)
            self._offsets[obj] = np.array([p["dx"], p["dy"], p["dz"]])
            return cid
        if d.action == Action.PLACE:
            return self.console.place(d.params["object"], d.params["position"], d.params["rpy_deg"], request=h.id)
        if d.action == Action.SKIP:
            return self.console.skip(request=h.id)
        if d.action == Action.RETRY:
            self._retries[h.element] = self._retries.get(h.element, 0) + 1
            return self.console.retry(request=h.id)
        if d.action == Action.RESET:
            return self.console.reset(request=h.id)
        self._stopped.add(h.id)
        return self.console.abort()  # the whole mission, not just the step that asked
