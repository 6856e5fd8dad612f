"""Rebuilding an engine's run from its journal (after a SIGKILL of the flight process)."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from flight.taskforce.block import Block
from flight.taskforce.engine import PendingConfirm
from flight.taskforce.events import ElementEvent, Route
from flight.taskforce.help import PendingHelp
from flight.taskforce.task import Task
from shared.operator_vocabulary import Action, AutonomyLevel
from shared.states import ElementState as S

if TYPE_CHECKING:
    from flight.taskforce.engine import Engine

__all__ = ["replay", "INTERRUPTED"]

INTERRUPTED = "interrupted"  # reason of the help request for a non-repeat-safe Task cut by a crash


def _route_table(engine: Engine) -> dict[tuple[str, int], Route]:
    table: dict[tuple[str, int], Route] = {}
    for el in engine.by_path.values():
        if isinstance(el, Block):
            for routes in el.routes.values():
                for r in routes:
                    table[(el.path, r.index)] = r
    return table


def replay(engine: Engine, records: list[dict[str, Any]], *, autonomy_given: bool) -> None:
    """Apply the journal ``records`` to a freshly built ``engine`` (same tree) and resume."""
    hdrs = [r for r in records if r["k"] == "hdr"]
    if not hdrs:
        raise ValueError("the journal has no header: not a TaskForce journal")
    if hdrs[0]["paths"] != list(engine.by_path) or hdrs[0]["root"] != engine.root.type_name:
        raise ValueError(f"the journal is for block {hdrs[0]['root']!r} with a different tree; cannot restore it into {engine.root.type_name!r}")
    engine.epoch = hdrs[0]["t"]
    states: dict[str, dict[str, Any]] = {}
    started: dict[str, dict[str, Any]] = {}
    events: dict[int, ElementEvent] = {}
    delivered: set[tuple[int, str, int]] = set()
    holds: dict[int, tuple[int, str, int, float]] = {}
    memory: dict[str, dict[str, Any]] = {}
    helps: dict[str, dict[str, Any]] = {}
    level = hdrs[0].get("aut", int(engine.autonomy))
    max_help = max_confirm = 0
    for rec in records:
        k = rec["k"]
        if k == "st":
            states[rec["p"]] = rec
            if "in" in rec:
                started[rec["p"]] = rec
            if "ev" in rec:
                events[rec["ev"]["q"]] = ElementEvent(rec["ev"]["q"], rec["p"], rec["o"], rec["ev"]["p"], rec["t"])
        elif k == "ev":
            events[rec["q"]] = ElementEvent(rec["q"], rec["src"], rec["n"], rec["p"], rec["t"])
        elif k == "dl":
            delivered.add((rec["q"], rec["b"], rec["i"]))
        elif k == "hold":
            holds[rec["id"]] = (rec["q"], rec["b"], rec["i"], rec.get("t", 0.0))
            max_confirm = max(max_confirm, rec["id"])
        elif k == "conf":
            holds.pop(rec["id"], None)
        elif k == "mem":
            memory.setdefault(rec["p"], {}).update(rec["v"])
        elif k == "smem":
            if engine.memory is None:
                raise ValueError("the journal holds step memory but the engine was given no memory to restore it into")
            engine.memory.apply(rec["v"])
        elif k == "help":
            helps[rec["id"]] = {f: v for f, v in rec.items() if f != "k"}
            max_help = max(max_help, int(rec["id"].lstrip("h")))
        elif k == "resp":
            helps.pop(rec["id"], None)
        elif k == "aut":
            level = rec["l"]
    seqs = [q for q in events] + [r["q"] for r in started.values() if "q" in r]
    engine._seq = itertools.count(max(seqs, default=0) + 1)
    engine._help_ids = itertools.count(max_help + 1)
    engine._confirm_ids = itertools.count(max_confirm + 1)
    if not autonomy_given:
        engine.autonomy = AutonomyLevel(level)
    engine._j({"k": "restore", "t": engine.clock.now(), "records": len(records)})

    # 1. states, start events, memory, as they were
    for path, rec in states.items():
        el = engine.by_path[path]
        el.state = S(rec["s"])
        if rec.get("prev") is not None:
            el._before_pause = S(rec["prev"])
        if "o" in rec:
            el.outcome = rec["o"]
    for path, rec in started.items():
        engine.by_path[path].start_event = ElementEvent(rec.get("q", 0), "journal", "start", rec["in"], rec["t"])
    for path, values in memory.items():
        el = engine.by_path[path]
        if isinstance(el, Task):
            el.memory.update(values)
    for hid, d in helps.items():
        engine.help[hid] = PendingHelp.from_dict(d)
    table = _route_table(engine)
    for cid, (q, b, i, t) in holds.items():
        r = table[(b, i)]
        engine._confirms[cid] = PendingConfirm(cid, events[q], r, b, t)
        if r.handler == "start" and r.target.state is S.WAITING_OPERATOR:
            r.target._confirm_wait = True
    held_keys = {(q, b, i) for q, b, i, _ in holds.values()}

    # 2. what was running: Blocks continue, Tasks that know how to resume (on_restore: look at
    # the robot as it is now, keep a count) do so, other repeat-safe Tasks restart, the rest ask
    askers = {h.asker for h in engine.help.values()}
    now = engine.clock.now()
    for el in list(engine.by_path.values()):
        if el.state not in (S.RUNNING, S.PAUSED, S.WAITING_OPERATOR) or el._confirm_wait:
            continue
        paused = el.state is S.PAUSED
        if el.timeout is not None:
            if paused or el.state is S.WAITING_OPERATOR:
                engine._remaining[el.path] = el.timeout
            else:
                engine._deadlines[el.path] = now + el.timeout
        if not isinstance(el, Task) or el.path in askers:
            continue
        if el.restores:
            _restart(engine, el, paused, el.on_restore)
        elif el.repeat_safe:
            _restart(engine, el, paused, el.on_start)
        else:
            el.state = S.RUNNING
            engine.request_help(
                el, INTERRUPTED,
                {"tried": f"{el.path} ({el.type_name}) was running when the flight process stopped; "
                          "it is not safe to repeat, so it was not run again",
                 "started_at": el.start_event.t if el.start_event else None, "repeat_safe": False},
                (Action.RETRY, Action.SKIP, Action.ABORT),
            )
            if paused:
                el._before_pause = S.WAITING_OPERATOR

    # 3. events not delivered yet, in their order
    for q in sorted(events):
        ev = events[q]
        src = engine.by_path.get(ev.source)
        if src is None or src.parent is None:
            continue
        routes = src.parent.routes.get((src.name, ev.name), ())
        todo = [r for r in routes if (q, src.parent.path, r.index) not in delivered
                and (q, src.parent.path, r.index) not in held_keys]
        if todo:
            engine._queue.append((ev, todo, src.parent.path))


def _restart(engine: Engine, task: Task, paused: bool, hook: Callable[[ElementEvent], str | None]) -> None:
    ev = task.start_event or ElementEvent(0, "journal", "start", {}, engine.clock.now())
    engine._j({"k": "st", "p": task.path, "s": int(task.state), "t": engine.clock.now(), "in": ev.payload,
               "q": ev.seq, "restart": 1})
    try:
        res = hook(ev)
    except Exception as exc:
        engine._crash(task, exc)
        return
    if res is not None:
        engine._finish(task, res, {})
    if task.state.final:
        return
    if paused:
        task.on_pause()
    elif task._ticks:
        engine._ticking[task.path] = task
