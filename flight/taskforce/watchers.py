"""Watchers: ordinary Tasks that subscribe to other elements' outcomes, retry and correct, and ask
the operator only when their own corrections have run out (the paper's Plan_Watcher and
Execute_Watcher, and its verification steps).

Wiring in a Block (YAML)::

    - self.start -> plan_watcher.start         # a watcher runs as long as its Block
    - plan.failed -> plan_watcher.failed
    - plan.planned -> plan_watcher.succeeded
    - plan_watcher.replan -> plan.start        # "go back and replan"

On the failure that exhausts it the watcher pauses its Block (``pause: true``), raises ONE
help request about the failing element, and waits. The operator's answer:
``retry`` -- start counting again and emit the retry event; ``adjust`` -- emit ``adjust`` with
the operator's data (e.g. a template offset) and then the retry event; ``skip`` -- skip the
failing element (or ``skip_target``), so the flow goes on as if it had succeeded;
``abort`` -- abort the Block.
"""

from __future__ import annotations

from typing import Any, ClassVar

from flight.taskforce.events import ElementEvent
from flight.taskforce.help import PendingHelp
from flight.taskforce.registry import register_task
from flight.taskforce.task import Param, Task, handler
from shared.operator_vocabulary import DEFAULT_RESPONSES, Action

__all__ = ["RetryWatcher", "PlanWatcher", "ExecuteWatcher", "VerifyWatcher"]


class RetryWatcher(Task):
    """Counts consecutive failures of what it watches; retries, then asks."""

    outcomes = ("done",)
    retry_event: ClassVar[str] = "retry"
    what: ClassVar[str] = "attempts"
    repeat_safe = True

    def on_start(self, event: ElementEvent) -> str | None:
        self.remember(failures=0, tried=[], asking=False)
        return None

    def on_restore(self, event: ElementEvent) -> str | None:
        """After a crash the count goes on from the journal: a restart is no fresh budget."""
        return None

    def limit(self) -> int:
        """The failure count at which the watcher stops retrying and asks."""
        return self.p["max_retries"] + 1

    def correction_for(self, failures: int) -> str:
        """The event to emit after ``failures`` consecutive failures (below the limit)."""
        return self.retry_event

    @handler("failed")
    def failed(self, event: ElementEvent) -> None:
        if self.memory.get("asking"):
            return
        n = self.memory.get("failures", 0) + 1
        tried = [*self.memory.get("tried", []),
                 {"source": event.source, "event": event.name, "t": event.t,
                  "reason": event.payload.get("reason", event.payload.get("error", event.name))}][-10:]
        self.remember(failures=n, tried=tried, last=dict(event.payload))
        if n < self.limit():
            self.emit(self.correction_for(n), attempt=n + 1, reason=tried[-1]["reason"])
            return
        self.remember(asking=True)
        block = self.parent.path if self.parent is not None else None
        context: dict[str, Any] = {"tried": tried, "failures": n}
        for key in ("estimates", "image_ref", "goal"):
            if key in event.payload:
                context[key] = event.payload[key]
        self.request_help(
            f"{n} failed {self.what} of {event.source}: {tried[-1]['reason']}",
            context=context, responses=DEFAULT_RESPONSES,
            pause=block if self.p["pause"] else None, about=event.source,
        )

    @handler("succeeded")
    def succeeded(self, event: ElementEvent) -> None:
        if self.memory.get("failures"):
            self.remember(failures=0, tried=[])

    def on_help_response(self, request: PendingHelp, response: str, data: dict[str, Any]) -> None:
        self.remember(asking=False)
        eng = self._eng()
        if response in (Action.RETRY, Action.ADJUST):
            self.remember(failures=0)
            if response == Action.ADJUST:
                self.emit("adjust", **data)
            self.emit(self.retry_event, attempt=1, operator=response, **data)
        elif response == Action.SKIP:
            target = request.element
            if self.p["skip_target"] == "self" and self.parent is not None:
                target = self.parent.path
            elif self.p["skip_target"] and self.parent is not None:
                target = f"{self.parent.path}.{self.p['skip_target']}"
            eng.skip(target)
        elif response == Action.ABORT and self.parent is not None:
            eng.abort(self.parent.path)


_COMMON = (
    Param("pause", bool, True, doc="pause the enclosing block while asking"),
    Param("skip_target", str, "", doc="sibling to skip on the operator's 'skip' ('self': the whole block; default: the failing element)"),
)


@register_task("plan_watcher")
class PlanWatcher(RetryWatcher):
    """On a failed plan, force a replan; after ``max_failures`` failed plans, pause and ask."""

    events = ("replan", "adjust")
    retry_event = "replan"
    what = "plans"
    params = (Param("max_failures", int, 5, (1, 100)), *_COMMON)

    def limit(self) -> int:
        return self.p["max_failures"]


@register_task("execute_watcher")
class ExecuteWatcher(RetryWatcher):
    """On a failed execution, retry up to ``max_retries`` times, then pause and ask."""

    events = ("retry", "adjust")
    what = "executions"
    params = (Param("max_retries", int, 2, (0, 100)), *_COMMON)


@register_task("verify_watcher")
class VerifyWatcher(RetryWatcher):
    """The verification pattern: a check failed after an action -> redo the action once, then ask."""

    events = ("retry", "adjust")
    what = "checks"
    params = (Param("max_retries", int, 1, (0, 100)), *_COMMON)
