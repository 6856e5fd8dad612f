"""What the running block sends down, and when: state changes batched, failures as events,
help requests with a snapshot, snapshots on command, the final report (or a teleoperated
step's ``step_done``). The same lines go into the flight recording."""

from __future__ import annotations

import logging
from typing import Any

from flight.affordance.scene import PlanningScene
from flight.app import FlightApp
from flight.help_view import camera_view, snapshot_jpeg
from flight.mission_time import MissionTime
from flight.perception.dictionary import ObjectDictionary
from flight.recording import FlightRecorder
from flight.robot.interface import RobotInterface
from flight.task_library.memory import StepMemory
from flight.taskforce import ElementEvent, Engine
from flight.taskforce.help import PendingHelp
from flight.taskforce.render import graph
from flight.taskforce.report import StateReporter
from shared.clock import Clock
from shared.delivery import PRIORITY_BULK, PRIORITY_CONTROL, PRIORITY_REPORT
from shared.protocol import CameraView, Event, FinalReport, HelpRequest

__all__ = ["Downlink", "REPORT_PERIOD_S", "SNAPSHOT_QUALITY"]

log = logging.getLogger("flight.downlink")
SNAPSHOT_QUALITY = 55
REPORT_PERIOD_S = 2.0  # a batch of state changes goes down this long after its first change
DEFAULT_CAMERA = "head_left"


class Downlink:
    """The downlink of one block at a time (:meth:`attach` hands it the next one)."""

    def __init__(self, app: FlightApp, clock: Clock, robot: RobotInterface, recorder: FlightRecorder,
                 scene: PlanningScene, dictionary: ObjectDictionary, counters: dict[str, Any],
                 time: MissionTime) -> None:
        self.app, self.clock, self.robot, self.recorder = app, clock, robot, recorder
        self.scene, self.dictionary, self.counters, self.time = scene, dictionary, counters, time
        self.help_count = 0  # help requests sent down since the flight started
        self.engine: Engine | None = None
        self.mode = ""  # "mission" or "step:<name>"
        self.started_at: float | None = None  # on board, when the running block started
        self._reporter: StateReporter | None = None
        self._batch_opened: float | None = None  # mission time of the oldest change not yet sent
        self._final_sent = False

    def attach(self, engine: Engine, mode: str, started_at: float | None = None) -> None:
        """Report ``engine``'s block from now on (a restored one that had ended is not reported again)."""
        self.engine, self.mode, self.started_at = engine, mode, started_at
        self._final_sent = engine.finished
        self._reporter = StateReporter(engine, send=lambda b: self.app.endpoint.send(
            b, stream=PRIORITY_REPORT, priority=PRIORITY_REPORT), batch=True)
        self._batch_opened = None
        engine.on_help_request(self.on_help)
        engine.on_event(self._on_event)
        engine.on_state_change(self._on_state)

    def flush(self, *, force: bool = False) -> None:
        """State changes go down batched: a batch opens with its first change and goes down
        REPORT_PERIOD_S later (at once before a help request or the final report). A step's end
        and the next step's start, a second or two apart, then share one small bundle, and an
        element that started and ended inside the window costs one change, not two."""
        if self._reporter is None or not self._reporter.pending:
            return
        now = self.clock.now()
        if self._batch_opened is None:
            self._batch_opened = now
        if force or now >= self._batch_opened + REPORT_PERIOD_S:
            self._reporter.flush()
            self._batch_opened = None
            self.time.save()  # what the robot computed and waited goes on after a restart

    def on_help(self, req: PendingHelp) -> None:
        self.ask(req.id, req.element, req.reason, req.context, list(req.responses))

    def ask(self, help_id: str, element: str, reason: str, context: dict[str, Any], responses: list[str]) -> None:
        """One help request down, with a snapshot, after the state changes that led to it."""
        self.flush(force=True)
        self.help_count += 1
        now, small = self.clock.now(), _small(context)
        jpeg, view = self.snapshot()
        self.app.send_down(HelpRequest(help_id, element, reason, small, responses, jpeg, now, view), PRIORITY_CONTROL)
        self.recorder.help_request(now, f"help {help_id} {element}: {reason}", small)

    def send_snapshot(self, camera: str = DEFAULT_CAMERA) -> None:
        """One JPEG of ``camera`` down as a ``snapshot`` Event (bulk)."""
        self.app.send_down(Event("", "snapshot", self.clock.now(), {"camera": camera, "jpeg": self.snapshot(camera)[0]}),
                           PRIORITY_BULK)

    def snapshot(self, camera: str = DEFAULT_CAMERA) -> tuple[bytes | None, CameraView | None]:
        """A JPEG of ``camera`` now and how it was taken (None, None from a blind camera)."""
        try:
            frame = self.robot.capture(camera)
        except Exception as exc:  # a blind camera must not stop a report
            log.warning("snapshot from %s failed: %s", camera, exc)
            return None, None
        jpeg = snapshot_jpeg(frame, SNAPSHOT_QUALITY)
        return jpeg, camera_view(frame, self.scene, self.dictionary) if jpeg else None

    def final(self, reason: str = "") -> None:
        """The block ended: its final report down, once (a step's ``step_done`` and a snapshot)."""
        engine = self.engine
        if self._final_sent or engine is None:
            return
        self._final_sent = True
        self.time.waited()
        self.flush(force=True)
        outcome = engine.outcome or ("aborted" if engine.root.state.name == "ABORTED" else "failed")
        figures: dict[str, Any] = {"mode": self.mode, "help_requests": self.help_count, **self.counters,
                                   **self.time.figures(), "started": self.started_at}
        if reason:
            figures["reason"] = reason
        findings = engine.memory.findings() if isinstance(engine.memory, StepMemory) else {}
        if findings:  # an inspection's table: slot -> what was found there
            figures["inspection"] = findings
        if self.mode.startswith("step:"):
            step = self.mode.split(":", 1)[1]
            self.app.send_down(Event(engine.root.path, "step_done", self.clock.now(),
                                     {"step": step, "outcome": outcome, "reason": reason,
                                      "started": self.started_at}), PRIORITY_REPORT)
            self.send_snapshot()
        else:
            self.app.send_down(FinalReport(outcome, self.clock.now(), figures), PRIORITY_CONTROL)
        log.info("%s ended: %s %s", self.mode, outcome, figures)

    def _on_event(self, ev: ElementEvent) -> None:
        """Failures (with their reasons) go down as events; the states travel as StateReports."""
        if ev.name in ("failed", "timeout") or ev.name in ("recover", "replan", "retry"):
            data = {k: ev.payload[k] for k in ("reason", "detail", "attempt") if k in ev.payload}
            if "detail" in data:
                data["detail"] = str(data["detail"])[:120]
            self.app.send_down(Event(ev.source, ev.name, ev.t, data), PRIORITY_REPORT)
        self.recorder.event(ev.t, f"{ev.source}.{ev.name}", data=_small(ev.payload))

    def _on_state(self, el: Any, state: Any, t: float) -> None:
        """The block graph in the recording, redrawn when a step of the mission changes state."""
        if self.engine is not None and (el.parent is None or el.parent is self.engine.root):
            self.recorder.block_graph(t, graph(self.engine))


def _small(data: dict[str, Any], limit: int = 600) -> dict[str, Any]:
    """Context for the downlink, with long values cut (help requests must stay compact)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        text = repr(value)
        out[key] = value if len(text) <= limit else text[:limit] + "..."
    return out
