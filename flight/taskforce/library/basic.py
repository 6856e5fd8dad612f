"""Generic library Tasks: the glue of flows (relay, wait, join, caller, repeat)."""

from __future__ import annotations

from typing import Any

from flight.taskforce.events import ElementEvent
from flight.taskforce.registry import register_task
from flight.taskforce.task import Param, Task, handler
from shared.states import ElementState

__all__ = ["Relay", "Wait", "Join", "Caller", "Repeat"]


@register_task("relay")
class Relay(Task):
    """Ends as soon as it starts, with ``outcome`` (a linear flow's junction, or a stand-in; a
    Block param for the outcome makes it a switch), a failure naming ``reason`` and ``detail``."""

    outcomes = ("done", "failed")
    params = (Param("outcome", str, "done", choices=("done", "failed")),
              Param("reason", str, "", doc="a failure's reason ('': none)"),
              Param("detail", str, ""))

    def on_start(self, event: ElementEvent) -> str | None:
        if self.p["outcome"] == "failed" and self.p["reason"]:
            self.finish("failed", reason=self.p["reason"], detail=self.p["detail"])
            return None
        return self.p["outcome"]


@register_task("wait")
class Wait(Task):
    """Waits ``duration`` seconds of mission time while RUNNING; paused time does not count."""

    outcomes = ("done",)
    params = (Param("duration", float, 1.0, (0.0, 86400.0)),)

    def on_start(self, event: ElementEvent) -> str | None:
        self._elapsed = 0.0
        self._since = self.now
        return None

    def update(self) -> str | None:
        return "done" if self._elapsed + (self.now - self._since) >= self.p["duration"] else None

    def on_pause(self) -> None:
        self._elapsed += self.now - self._since

    def on_resume(self) -> None:
        self._since = self.now

    @property
    def elapsed(self) -> float:
        return self._elapsed + (self.now - self._since if self.state is ElementState.RUNNING else 0.0)


@register_task("join")
class Join(Task):
    """Ends ``done`` after ``count`` ``arrive`` events (an AND-join of parallel branches).
    Start it with its Block so that it listens before the branches end."""

    outcomes = ("done",)
    params = (Param("count", int, 2, (1, 1000)),)

    def on_start(self, event: ElementEvent) -> str | None:
        self.remember(arrived=[])
        return None

    @handler("arrive")
    def arrive(self, event: ElementEvent) -> None:
        self.remember(arrived=[*self.memory.get("arrived", []), event.source])
        if len(self.memory["arrived"]) >= self.p["count"]:
            self.finish("done", arrived=self.memory["arrived"])


@register_task("caller")
class Caller(Task):
    """The paper's X: on start it emits ``call`` (to Y), waits for ``returned`` (Y's outcome
    routed back), then ends ``done`` -- or ``failed`` if Y's event was a failure."""

    outcomes = ("done", "failed")
    events = ("call",)
    params = (Param("payload", dict, None, doc="sent with the call"),)

    def on_start(self, event: ElementEvent) -> str | None:
        self.emit("call", **(self.p["payload"] or {}), **event.payload)
        return None

    @handler("returned")
    def returned(self, event: ElementEvent) -> None:
        failed = event.name in ("failed", "timeout", "aborted", "error")
        payload: dict[str, Any] = {"returned": event.source, "event": event.name}
        self.finish("failed" if failed else "done", **payload)


@register_task("repeat")
class Repeat(Task):
    """A loop: emits ``again`` on start and on each ``next`` until it has done so ``times`` times,
    then ends ``done`` at the following ``next``."""

    outcomes = ("done",)
    events = ("again",)
    params = (Param("times", int, 1, (1, 10_000_000)),)

    def on_start(self, event: ElementEvent) -> str | None:
        self.count = 1
        self.emit("again", i=1)
        return None

    @handler("next")
    def next_(self, event: ElementEvent) -> None:
        if self.count >= self.p["times"]:
            self.finish("done", count=self.count)
        else:
            self.count += 1
            self.emit("again", i=self.count)
