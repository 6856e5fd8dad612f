"""The onboard engine: single-threaded, deterministic dispatch of events on an injected Clock.

The flight process runs ``while True: app.poll(); engine.tick()``. One :meth:`Engine.tick`
dispatches the queued events (FIFO), updates every RUNNING Task that has an ``update``, fires
timeouts, and dispatches what that produced. Nothing here blocks: a Task that moves the robot
makes progress across ticks, so the operator's pause or abort lands between two ticks.

Operator controls (:meth:`pause`, :meth:`resume`, :meth:`abort`, :meth:`retry`, :meth:`skip`,
:meth:`respond`, :meth:`confirm`, :meth:`set_autonomy`) work at any element path. Every event
and state change goes to the journal; :meth:`Engine.restore` rebuilds a run after a crash.
"""

from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from flight.taskforce.block import Block
from flight.taskforce.events import SELF, ElementEvent, Route
from flight.taskforce.help import PendingHelp
from flight.taskforce.journal import Journal, read_journal, repair
from flight.taskforce.memory import JournaledMemory
from flight.taskforce.task import Element, Task
from shared.clock import Clock
from shared.operator_vocabulary import Action, AutonomyLevel
from shared.states import ElementState, element_id

__all__ = ["Engine", "OperatorError", "PendingConfirm"]

S = ElementState
_ACTIVE = (S.RUNNING, S.PAUSED, S.WAITING_OPERATOR)
OPERATOR = "operator"

StateHook = Callable[[Element, ElementState, float], None]


class OperatorError(ValueError):
    """An operator command that cannot apply (unknown element, wrong state); nothing changed."""


@dataclass
class PendingConfirm:
    """A transition held by the autonomy level until the operator confirms it."""

    id: int
    event: ElementEvent
    route: Route
    block: str  # path of the Block whose subscription it is
    t: float

    def describe(self) -> dict[str, Any]:
        return {"id": self.id, "event": f"{self.event.source}.{self.event.name}",
                "target": f"{self.route.target.path}.{self.route.handler}",
                "required": self.route.autonomy.label, "t": self.t}


class Engine:
    def __init__(
        self,
        root: Element,
        clock: Clock,
        *,
        journal: Journal | str | Path | None = None,
        autonomy: AutonomyLevel | str = AutonomyLevel.HIGH,
        max_events_per_tick: int = 100_000,
        services: Any = None,
        memory: JournaledMemory | None = None,
    ) -> None:
        self.root = root
        self.clock = clock
        self.autonomy = AutonomyLevel.parse(autonomy)
        self.max_events_per_tick = max_events_per_tick
        self.services = services  # opaque to TaskForce: what library Tasks of the robot need
        self.journal = Journal(journal) if isinstance(journal, (str, Path)) else journal
        self.by_path: dict[str, Element] = {}
        self.by_eid: dict[int, Element] = {}
        self._index(root, None)
        self._queue: deque[tuple[ElementEvent, list[Route], str]] = deque()
        self._seq = itertools.count(1)
        self._ticking: dict[str, Task] = {}
        self._deadlines: dict[str, float] = {}
        self._remaining: dict[str, float] = {}  # frozen timeouts of paused/waiting elements
        self._held: list[tuple[ElementEvent, Route, str]] = []  # deliveries into paused elements
        self._confirms: dict[int, PendingConfirm] = {}
        self._confirm_ids = itertools.count(1)
        self._help_ids = itertools.count(1)
        self.help: dict[str, PendingHelp] = {}
        self.outcome: str | None = None
        self.events_dispatched = 0
        self.state_seq = 0  # state changes so far (orders the downlink's reports)
        self.ticks = 0
        self.epoch = clock.now()
        self._state_hooks: list[StateHook] = []
        self._help_hooks: list[Callable[[PendingHelp], None]] = []
        self._confirm_hooks: list[Callable[[PendingConfirm], None]] = []
        self._event_hooks: list[Callable[[ElementEvent], None]] = []
        self._j({"k": "hdr", "root": root.type_name, "paths": list(self.by_path), "t": self.epoch,
                 "aut": int(self.autonomy)})
        # what the steps learn (poses planned with, references of checks): this engine owns it and
        # journals every change; a memory carried over from an earlier engine starts its journal
        self.memory = memory
        if memory is not None:
            for change in memory.snapshot():
                self._j({"k": "smem", "v": change})
            memory.bind(lambda change: self._j({"k": "smem", "v": change}))
        for el in self.by_path.values():
            if isinstance(el, Task):
                el.setup()

    def _index(self, el: Element, parent: Block | None) -> None:
        el.path = f"{parent.path}.{el.name}" if parent is not None else el.name
        el.parent = parent
        el.engine = self
        el.eid = element_id(el.path)
        other = self.by_eid.get(el.eid)
        if other is not None:
            raise ValueError(f"element ids of {el.path!r} and {other.path!r} collide; rename one")
        self.by_path[el.path] = el
        self.by_eid[el.eid] = el
        if isinstance(el, Block):
            for c in el.children.values():
                self._index(c, el)

    # ------------------------------------------------------------------ hooks
    def on_state_change(self, fn: StateHook) -> None:
        """``fn(element, state, t)`` after every state change (the downlink's state reports)."""
        self._state_hooks.append(fn)

    def on_help_request(self, fn: Callable[[PendingHelp], None]) -> None:
        """``fn(request)`` whenever a help request is raised (the flight app sends it down)."""
        self._help_hooks.append(fn)

    def on_confirm_request(self, fn: Callable[[PendingConfirm], None]) -> None:
        """``fn(pending)`` whenever the autonomy level holds a transition."""
        self._confirm_hooks.append(fn)

    def on_event(self, fn: Callable[[ElementEvent], None]) -> None:
        self._event_hooks.append(fn)

    # ------------------------------------------------------------------ running
    def start(self, **payload: Any) -> None:
        """Start the root element (the one operator command of the mission)."""
        self._op("start", self.root.path)
        self._start(self.root, self._event(OPERATOR, "start", payload))

    @property
    def finished(self) -> bool:
        return self.root.state.final

    def tick(self) -> int:
        """One step: dispatch, update running Tasks, fire timeouts, dispatch. Returns events dispatched."""
        n = self._dispatch()
        for task in list(self._ticking.values()):
            if task.state is not S.RUNNING or self._ticking.get(task.path) is not task:
                continue
            try:
                res = task.update()
            except Exception as exc:  # a Task's bug ends that Task, not the engine
                self._crash(task, exc)
                continue
            if res is not None:
                self._finish(task, res, {})
        if self._deadlines:
            now = self.clock.now()
            for path, deadline in list(self._deadlines.items()):
                if now >= deadline and path in self._deadlines:
                    self._finish(self.by_path[path], "timeout", {"timeout": self.by_path[path].timeout})
        n += self._dispatch()
        self.ticks += 1
        if self.journal is not None:
            self.journal.sync()
        return n

    def busy(self) -> bool:
        """Anything left to do without the operator: events, running Tasks, armed timeouts."""
        return bool(self._queue or self._ticking or self._deadlines)

    def run_until_idle(self, max_ticks: int = 10_000, *, dt: float = 0.0) -> int:
        """Tick until nothing is left to do (tests); advance a ManualClock by ``dt`` per tick."""
        for i in range(max_ticks):
            if not self.busy():
                return i
            self.tick()
            if dt:
                self.clock.advance(dt)
        if self.busy():
            raise RuntimeError(f"engine still busy after {max_ticks} ticks")
        return max_ticks

    # ------------------------------------------------------------------ events
    def _event(self, source: str, name: str, payload: dict[str, Any]) -> ElementEvent:
        return ElementEvent(next(self._seq), source, name, payload, self.clock.now())

    def emit(self, el: Element, name: str, payload: dict[str, Any]) -> ElementEvent:
        """Queue ``el``'s event ``name`` to the subscribers its Block declared."""
        ev = self._event(el.path, name, payload)
        self._j({"k": "ev", "q": ev.seq, "src": ev.source, "n": name, "p": payload, "t": ev.t})
        self._enqueue(ev, el)
        return ev

    def _enqueue(self, ev: ElementEvent, el: Element) -> None:
        parent = el.parent
        if parent is None:
            return
        routes = parent.routes.get((el.name, ev.name))
        if routes:
            self._queue.append((ev, routes, parent.path))

    def _dispatch(self) -> int:
        n = 0
        q = self._queue
        while q and n < self.max_events_per_tick:
            ev, routes, block = q.popleft()
            n += 1
            for hook in self._event_hooks:
                hook(ev)
            for r in routes:
                self._route(ev, r, block)
        self.events_dispatched += n
        return n

    def _route(self, ev: ElementEvent, r: Route, block: str) -> None:
        if r.autonomy.holds(self.autonomy):
            self._hold(ev, r, block)
        else:
            self._deliver(ev, r, block)

    def _paused_at(self, el: Element | None) -> bool:
        while el is not None:
            if el.state is S.PAUSED:
                return True
            el = el.parent
        return False

    def _deliver(self, ev: ElementEvent, r: Route, block: str) -> None:
        target = r.target
        if self._paused_at(target):
            self._held.append((ev, r, block))
            return
        if self.journal is not None:
            self._j({"k": "dl", "q": ev.seq, "b": block, "i": r.index})
        if r.outward:  # the Block's own outcome or event
            if target.state not in _ACTIVE:
                return
            if r.handler in target.outcomes:
                self._finish(target, r.handler, ev.payload)
            else:
                self.emit(target, r.handler, ev.payload)
        elif r.handler == "start":
            self._start(target, ev)
        elif target.state is S.RUNNING or (target.state is S.WAITING_OPERATOR and isinstance(target, Task)):
            if isinstance(target, Block):
                for inner in target.routes.get((SELF, r.handler), ()):
                    self._route(ev, inner, target.path)
            else:
                try:
                    getattr(target, target._handlers[r.handler])(ev)
                except Exception as exc:
                    self._crash(target, exc)  # type: ignore[arg-type]
        else:
            self._j({"k": "drop", "q": ev.seq, "p": target.path, "h": r.handler, "s": int(target.state)})

    def _hold(self, ev: ElementEvent, r: Route, block: str) -> None:
        pc = PendingConfirm(next(self._confirm_ids), ev, r, block, self.clock.now())
        self._confirms[pc.id] = pc
        self._j({"k": "hold", "id": pc.id, "q": ev.seq, "b": block, "i": r.index})
        if r.handler == "start" and r.target.state not in _ACTIVE:
            r.target._confirm_wait = True
            self._set(r.target, S.WAITING_OPERATOR)
        for hook in self._confirm_hooks:
            hook(pc)

    # ------------------------------------------------------------------ life of an element
    def _set(self, el: Element, state: ElementState, **extra: Any) -> None:
        el.state = state
        self.state_seq += 1
        t = self.clock.now()
        if self.journal is not None:
            self._j({"k": "st", "p": el.path, "s": int(state), "t": t, **extra})
        for hook in self._state_hooks:
            hook(el, state, t)

    def _active(self, el: Element) -> bool:
        return el.state in _ACTIVE and not el._confirm_wait

    def _start(self, el: Element, ev: ElementEvent) -> None:
        if self._active(el):
            self._stop(el, None)  # a start while running restarts it
        el._confirm_wait = False
        el.start_event = ev
        el.outcome = None
        if isinstance(el, Block):
            for d in itertools.islice(el.walk(), 1, None):
                if d.state is not S.IDLE:
                    d._confirm_wait = False
                    self._set(d, S.IDLE)
        self._set(el, S.RUNNING, **{"in": ev.payload, "q": ev.seq})
        if el.timeout is not None:
            self._deadlines[el.path] = self.clock.now() + el.timeout
        if isinstance(el, Block):
            for r in el.routes.get((SELF, "start"), ()):
                self._route(ev, r, el.path)
            return
        assert isinstance(el, Task)
        try:
            res = el.on_start(ev)
        except Exception as exc:
            self._crash(el, exc)
            return
        if res is not None:
            self._finish(el, res, {})
        elif el._ticks and el.state is S.RUNNING:
            self._ticking[el.path] = el

    def finish(self, el: Element, outcome: str, payload: dict[str, Any]) -> None:
        """End ``el`` with ``outcome`` (a Task calling ``self.finish``)."""
        if outcome not in el.outcomes and outcome not in ("timeout", "error"):
            raise ValueError(f"{el.path}: {outcome!r} is not an outcome of {el.type_name} {el.outcomes}")
        self._finish(el, outcome, payload)

    def _finish(self, el: Element, outcome: str, payload: dict[str, Any]) -> None:
        if not self._active(el):
            return
        if outcome not in el.outcomes and outcome not in ("timeout", "error"):
            self._crash(el, ValueError(f"update() returned {outcome!r}, not an outcome of {el.type_name} {el.outcomes}"))
            return
        state = el.state_for(outcome)
        self._end(el, state)
        el.outcome = outcome
        ev = self._event(el.path, outcome, payload)
        self._set(el, state, o=outcome, ev={"q": ev.seq, "p": payload})
        if el is self.root:
            self.outcome = outcome
        self._enqueue(ev, el)

    def _crash(self, el: Element, exc: Exception) -> None:
        outcome = "failed" if "failed" in el.outcomes else "error"
        self._finish(el, outcome, {"error": f"{type(exc).__name__}: {exc}"})

    def _end(self, el: Element, state: ElementState) -> None:
        """Bookkeeping of an element that stops being active (children of a Block included)."""
        self._ticking.pop(el.path, None)
        self._deadlines.pop(el.path, None)
        self._remaining.pop(el.path, None)
        if isinstance(el, Task):
            try:
                el.on_terminate(state)
            except Exception as exc:  # noqa: BLE001 - report, never propagate
                self._j({"k": "err", "p": el.path, "e": repr(exc)})
        else:
            assert isinstance(el, Block)
            child_state = state if state in (S.ABORTED, S.SKIPPED) else (S.SUCCEEDED if state is S.SUCCEEDED else S.ABORTED)
            for c in el.children.values():
                if self._active(c):
                    self._end(c, child_state)
                    self._set(c, child_state)
                elif c.state is S.IDLE or c._confirm_wait:
                    c._confirm_wait = False
                    self._set(c, S.SKIPPED if state is not S.ABORTED else S.ABORTED)
                    if isinstance(c, Block):
                        self._end(c, c.state)
        self._drop_pending(el)

    def _drop_pending(self, el: Element) -> None:
        """Forget held deliveries, confirmations and help requests inside an element that ended."""
        prefix = el.path + "."
        keep = []
        for ev, r, block in self._held:
            if r.target.path.startswith(prefix):
                self._j({"k": "dl", "q": ev.seq, "b": block, "i": r.index, "x": 1})  # consumed, never delivered
            else:
                keep.append((ev, r, block))
        self._held = keep
        for pc in [pc for pc in self._confirms.values() if pc.route.target.path.startswith(prefix)]:
            del self._confirms[pc.id]
            self._j({"k": "conf", "id": pc.id, "x": 1})
        for req in [h for h in self.help.values() if h.asker.startswith(prefix)]:
            self._resolve(req, "cancelled", {})

    def _stop(self, el: Element, state: ElementState | None) -> None:
        """Stop an active element quietly (restart/retry); its subtree goes back to idle on start."""
        self._end(el, state or S.ABORTED)

    # ------------------------------------------------------------------ operator controls
    def _get(self, path: str) -> Element:
        el = self.by_path.get(path)
        if el is None:
            raise OperatorError(f"no element {path!r} in the tree")
        return el

    def _op(self, op: str, path: str, **extra: Any) -> None:
        self._j({"k": "op", "op": op, "p": path, "t": self.clock.now(), **extra})

    def pause(self, path: str) -> None:
        """Pause an element and everything running under it; nothing is lost or restarted."""
        el = self._get(path)
        if el.state is not S.RUNNING:
            raise OperatorError(f"cannot pause {path}: it is {el.state.name}")
        self._op("pause", path)
        now = self.clock.now()
        for d in el.walk():
            if d.state is S.RUNNING:
                if d.path in self._deadlines:
                    self._remaining[d.path] = self._deadlines.pop(d.path) - now
                self._ticking.pop(d.path, None)
                d._before_pause = S.RUNNING
                self._set(d, S.PAUSED, prev=int(S.RUNNING))
                if isinstance(d, Task):
                    d.on_pause()

    def resume(self, path: str) -> None:
        """Continue a paused element from exactly where it stopped."""
        el = self._get(path)
        if el.state is not S.PAUSED:
            raise OperatorError(f"cannot resume {path}: it is {el.state.name}, not PAUSED")
        self._op("resume", path)
        now = self.clock.now()
        for d in el.walk():
            if d.state is S.PAUSED:
                self._set(d, d._before_pause or S.RUNNING)
                d._before_pause = None
                if d.path in self._remaining:
                    self._deadlines[d.path] = now + self._remaining.pop(d.path)
                if isinstance(d, Task):
                    d.on_resume()
                    if d._ticks and d.state is S.RUNNING:
                        self._ticking[d.path] = d
        held, self._held = self._held, []
        for ev, r, block in held:
            self._deliver(ev, r, block)  # still-paused ones are held again, in order

    def abort(self, path: str) -> None:
        """End an element and everything under it: each ends ABORTED (or keeps its final state)."""
        el = self._get(path)
        if el.state.final:
            raise OperatorError(f"cannot abort {path}: it already ended {el.state.name}")
        self._op("abort", path)
        if self._active(el):
            self._end(el, S.ABORTED)
        elif isinstance(el, Block):
            self._end(el, S.ABORTED)
        el._confirm_wait = False
        self._set(el, S.ABORTED, o="aborted")
        el.outcome = "aborted"
        if el is self.root:
            self.outcome = "aborted"
        self.emit(el, "aborted", {})

    def skip(self, path: str) -> None:
        """End an active or failed element as if it succeeded: its success outcome is emitted."""
        el = self._get(path)
        if el.state in (S.IDLE, S.SUCCEEDED, S.SKIPPED, S.ABORTED):
            raise OperatorError(f"cannot skip {path}: it is {el.state.name}")
        self._op("skip", path)
        if self._active(el):
            self._end(el, S.SKIPPED)
        outcome = el.success_outcome()
        el.outcome = outcome
        ev = self._event(el.path, outcome, {"skipped": True})
        self._set(el, S.SKIPPED, o=outcome, ev={"q": ev.seq, "p": ev.payload})
        if el is self.root:
            self.outcome = outcome
        self._enqueue(ev, el)

    def retry(self, path: str, *, data: dict[str, Any] | None = None) -> None:
        """Run an element again from its start, with its last start payload (+ ``data``)."""
        el = self._get(path)
        if self._paused_at(el.parent):
            raise OperatorError(f"cannot retry {path}: its block is paused (resume it first)")
        self._op("retry", path, data=data or {})
        base = el.start_event.payload if el.start_event is not None else {}
        for req in [h for h in self.help.values() if h.asker == el.path]:
            self._resolve(req, "cancelled", {})
        self._start(el, self._event(OPERATOR, "start", {**base, **(data or {})}))

    def set_autonomy(self, level: AutonomyLevel | str | int) -> None:
        """Change the autonomy level; held transitions the new level allows fire now."""
        self.autonomy = AutonomyLevel.parse(level)
        self._j({"k": "aut", "l": int(self.autonomy), "t": self.clock.now()})
        for pc in list(self._confirms.values()):
            if not pc.route.autonomy.holds(self.autonomy):
                self.confirm(pc.id)

    def confirm(self, confirm_id: int) -> None:
        """Let a held transition fire (the operator's confirm)."""
        pc = self._confirms.pop(confirm_id, None)
        if pc is None:
            raise OperatorError(f"no pending confirmation {confirm_id}")
        self._j({"k": "conf", "id": confirm_id})
        if pc.route.target._confirm_wait:
            pc.route.target._confirm_wait = False
            self._set(pc.route.target, S.IDLE)
        self._deliver(pc.event, pc.route, pc.block)

    def pending_confirmations(self) -> list[PendingConfirm]:
        return list(self._confirms.values())

    # ------------------------------------------------------------------ help
    def request_help(
        self, asker: Task, reason: str, context: dict[str, Any], responses: tuple[str, ...],
        *, pause: str | None = None, about: str | None = None,
    ) -> PendingHelp:
        if pause is not None:
            self._get(pause)
        req = PendingHelp(f"h{next(self._help_ids)}", about or asker.path, asker.path, reason, context,
                          responses, self.clock.now(), pause)
        self._wait(asker)
        self.help[req.id] = req
        self._j({"k": "help", **req.to_dict()})
        if pause is not None and self._get(pause).state is S.RUNNING:
            self.pause(pause)
        for hook in self._help_hooks:
            hook(req)
        return req

    def _wait(self, task: Element) -> None:
        if task.state is S.RUNNING:
            if task.path in self._deadlines:
                self._remaining[task.path] = self._deadlines.pop(task.path) - self.clock.now()
            self._ticking.pop(task.path, None)
            self._set(task, S.WAITING_OPERATOR)

    def pending_help(self) -> list[PendingHelp]:
        return list(self.help.values())

    def answerable(self, help_id: str, response: str) -> PendingHelp:
        """The pending request ``help_id`` if it accepts ``response`` (else OperatorError), so a
        caller can check before it applies a correction the answer stands for."""
        req = self.help.get(help_id)
        if req is None:
            raise OperatorError(f"no pending help request {help_id!r}")
        if response not in req.responses:
            raise OperatorError(f"help request {help_id} accepts {list(req.responses)}, not {str(response)!r}")
        return req

    def respond(self, help_id: str, response: str, data: dict[str, Any] | None = None) -> None:
        """The operator's answer to a help request: retry, skip, adjust (with ``data``) or abort."""
        req = self.answerable(help_id, response)
        self._resolve(req, response, data or {})
        asker = self.by_path[req.asker]
        if asker.state is S.WAITING_OPERATOR:
            self._set(asker, S.RUNNING)
            if asker.path in self._remaining:
                self._deadlines[asker.path] = self.clock.now() + self._remaining.pop(asker.path)
            if isinstance(asker, Task) and asker._ticks:
                self._ticking[asker.path] = asker
        if response != Action.ABORT and req.paused is not None and self.by_path[req.paused].state is S.PAUSED:
            self.resume(req.paused)
        assert isinstance(asker, Task)
        try:
            asker.on_help_response(req, response, data or {})
        except OperatorError:
            raise
        except Exception as exc:
            self._crash(asker, exc)

    def _resolve(self, req: PendingHelp, response: str, data: dict[str, Any]) -> None:
        self.help.pop(req.id, None)
        self._j({"k": "resp", "id": req.id, "r": response, "d": data, "t": self.clock.now()})

    # ------------------------------------------------------------------ journal
    def _j(self, rec: dict[str, Any]) -> None:
        if self.journal is not None:
            self.journal.append(rec)

    def journal_memory(self, task: Task, values: dict[str, Any]) -> None:
        self._j({"k": "mem", "p": task.path, "v": values})

    @classmethod
    def restore(
        cls, root: Element, clock: Clock, journal_path: str | Path, *, autonomy: AutonomyLevel | str | None = None,
        fsync: str = "tick", services: Any = None, memory: JournaledMemory | None = None,
    ) -> Engine:
        """Rebuild a run from its journal after a crash and carry on appending to it.

        Final elements stay final; Blocks that were running go on; a running Task that says
        how to resume (``on_restore``) does so, a repeat-safe one restarts from its last start
        event, and any other is NOT run again: it waits for the operator with a help request
        saying why. The step memory (``memory``, empty when given) gets every change the
        journal holds. Events not yet delivered are delivered now."""
        from flight.taskforce.restore import replay

        repair(journal_path)
        records = list(read_journal(journal_path))
        engine = cls(root, clock, journal=Journal(journal_path, fsync=fsync), autonomy=autonomy or AutonomyLevel.HIGH,
                     services=services, memory=memory)
        replay(engine, records, autonomy_given=autonomy is not None)
        return engine
