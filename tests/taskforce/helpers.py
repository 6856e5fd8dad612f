"""Test Tasks (registered in a child registry, not the global library) and small helpers."""

from __future__ import annotations

import os
from typing import Any

from flight.taskforce import REGISTRY, ElementEvent, Engine, Param, Registry, Task, build, handler
from shared.clock import ManualClock

REG = Registry(parent=REGISTRY)


@REG.register_task("flaky")
class Flaky(Task):
    """Fails its first ``fail_times`` starts (reason no_plan), then succeeds; counts its starts."""

    outcomes = ("done", "failed")
    params = (Param("fail_times", int, 0, (0, 1000)), Param("reason", str, "no_plan"))

    def setup(self) -> None:
        self.starts = 0

    def on_start(self, event: ElementEvent) -> str | None:
        self.starts += 1
        self.last_payload = dict(event.payload)
        if self.starts <= self.p["fail_times"]:
            self.finish("failed", reason=self.p["reason"], estimates={"z": 0.91})
            return None
        return "done"


@REG.register_task("counter")
class Counter(Task):
    """Works ``ticks`` engine ticks (one unit of progress per tick), then ends done."""

    outcomes = ("done",)
    params = (Param("ticks", int, 5, (1, 10_000_000)),)

    def setup(self) -> None:
        self.starts = 0
        self.terminated: list[Any] = []

    def on_start(self, event: ElementEvent) -> str | None:
        self.starts += 1
        self.progress = 0
        return None

    def update(self) -> str | None:
        self.progress += 1
        return "done" if self.progress >= self.p["ticks"] else None

    def on_terminate(self, state: Any) -> None:
        self.terminated.append(state)


@REG.register_task("echo")
class Echo(Task):
    """Has a custom handler: ``poke`` makes it emit ``poked``; ``finish`` ends it."""

    outcomes = ("done",)
    events = ("poked",)

    @handler("poke")
    def poke(self, event: ElementEvent) -> None:
        self.emit("poked", n=event.payload.get("n", 0))

    @handler("stop")
    def stop(self, event: ElementEvent) -> None:
        self.finish("done")


@REG.register_task("logged_step")
class LoggedStep(Task):
    """Appends '<path> start' to a file when it starts (durably), works ``ticks`` ticks."""

    outcomes = ("done",)
    params = (Param("log", str, ""), Param("ticks", int, 2, (1, 10_000_000)))
    repeat_safe = True

    def on_start(self, event: ElementEvent) -> str | None:
        with open(self.p["log"], "a") as f:
            f.write(f"{self.path} start\n")
            f.flush()
            os.fsync(f.fileno())
        self.left = self.p["ticks"]
        return None

    def update(self) -> str | None:
        self.left -= 1
        return "done" if self.left <= 0 else None


@REG.register_task("unsafe_step")
class UnsafeStep(LoggedStep):
    """A LoggedStep that must not run twice (think: pulling the bag out)."""

    repeat_safe = False


def engine_for(spec: Any, **kw: Any) -> tuple[Engine, ManualClock, list[tuple[str, str]]]:
    """An engine on a ManualClock and the trace of (source, event) it dispatches."""
    clock = ManualClock()
    eng = Engine(build(spec, spec.name, REG), clock, **kw)
    trace: list[tuple[str, str]] = []
    eng.on_event(lambda ev: trace.append((ev.source, ev.name)))
    return eng, clock, trace


def states(engine: Engine) -> dict[str, str]:
    return {el.path: el.state.name for el in engine.root.walk()}
