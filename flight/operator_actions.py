"""Operator actions on board: one table from each :class:`Action` to the engine call that
answers it (with the planning-scene correction ``adjust`` and ``place`` stand for). A refused
action raises :class:`Rejected` before anything changed; every taken one goes into the recording."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from flight.affordance.scene import OffsetRejected, PlacementRejected, PlanningScene
from flight.app import FlightApp
from flight.dispatcher import Rejected
from flight.estop import EStop
from flight.perception.dictionary import ObjectDictionary
from flight.perception_recording import template_boxes
from flight.recording import FlightRecorder
from flight.taskforce import Engine, OperatorError
from shared.clock import Clock
from shared.operator_vocabulary import Action, AutonomyLevel
from shared.protocol import OperatorAction

__all__ = ["OperatorActions"]

Answer = Callable[[Engine, OperatorAction, str], None]  # (engine, action, target path)


class OperatorActions:
    """Answers the operator's actions on the running block (``engine()``, None between blocks)."""

    def __init__(self, engine: Callable[[], Engine | None], estop: EStop, scene: PlanningScene,
                 dictionary: ObjectDictionary, recorder: FlightRecorder, clock: Clock) -> None:
        self._engine, self.estop, self.scene, self.dictionary = engine, estop, scene, dictionary
        self.recorder, self.clock = recorder, clock
        self.table: dict[Action, Answer] = {
            Action.RETRY: lambda e, a, path: self._respond(e, a, Action.RETRY) if a.request else e.retry(path, data={}),
            Action.SKIP: lambda e, a, path: self._respond(e, a, Action.SKIP) if a.request else e.skip(path),
            # resuming what asked is retrying it
            Action.RESUME: lambda e, a, path: self._respond(e, a, Action.RETRY) if a.request else e.resume(path),
            Action.PAUSE: lambda e, a, path: e.pause(path),
            Action.ABORT: self._abort,
            Action.ADJUST: self._adjust,
            Action.PLACE: self._place,
            Action.AUTONOMY: lambda e, a, path: e.set_autonomy(_level(a.params.get("level"))),
            Action.RESET: lambda e, a, path: self.estop.reset(e, a.request),
        }

    def answer(self, action: OperatorAction, app: FlightApp) -> None:
        """The flight app's ``on_action``: apply ``action`` or raise :class:`Rejected`."""
        engine = self._engine()
        if engine is None:
            raise Rejected("unsupported", "no block is running")
        target = action.target or engine.root.path
        self.estop.guard(action.action)
        try:
            answer = self.table[Action(action.action)]
        except (ValueError, KeyError):
            raise Rejected("bad_args", f"unknown operator action {action.action!r} "
                                       f"(known: {', '.join(self.table)})") from None
        try:
            answer(engine, action, target)
        except OperatorError as exc:
            raise Rejected("bad_args", str(exc)) from None
        self.recorder.event(self.clock.now(), f"operator {action.action} {target}", data=dict(action.params))

    @staticmethod
    def _respond(engine: Engine, action: OperatorAction, response: Action, data: dict[str, Any] | None = None) -> None:
        engine.respond(action.request, response.value, data or {})

    def _abort(self, engine: Engine, action: OperatorAction, path: str) -> None:
        """An abort ends the mission, whatever it answers: nothing half-done keeps running."""
        estop = self.estop.end()
        if action.request and action.request != estop:
            try:
                self._respond(engine, action, Action.ABORT)
            except OperatorError:  # the request is gone: the abort below ends its asker anyway
                pass
        engine.abort(engine.root.path)

    def _answerable(self, engine: Engine, action: OperatorAction, response: Action) -> None:
        """A correction that names a help request must be one it accepts: checked before the
        scene changes, so a refused answer leaves nothing half-applied."""
        if action.request:
            engine.answerable(action.request, response.value)

    def _adjust(self, engine: Engine, action: OperatorAction, path: str) -> None:
        self._answerable(engine, action, Action.ADJUST)
        p = action.params
        obj = p.get("object")
        if not isinstance(obj, str):
            raise Rejected("bad_args", "adjust needs params.object")
        try:
            values = [float(p.get(k, 0.0)) for k in ("dx", "dy", "dz", "droll", "dpitch", "dyaw")]
        except (TypeError, ValueError):
            raise Rejected("bad_args", "adjust offsets must be numbers") from None
        try:
            self.scene.set_offset(obj, values[:3], values[3:])
        except (OffsetRejected, KeyError) as exc:
            raise Rejected("bad_args", str(exc).strip("'\"")) from None
        if action.request:
            self._respond(engine, action, Action.ADJUST, {"object": obj})

    def _place(self, engine: Engine, action: OperatorAction, path: str) -> None:
        self._answerable(engine, action, Action.PLACE)
        p = action.params
        obj = p.get("object")
        spec = self.dictionary.objects.get(obj) if isinstance(obj, str) else None
        if spec is None:
            known = ", ".join(sorted(self.dictionary.objects))
            raise Rejected("bad_args", f"place needs params.object, one of {known}")
        try:
            position = [float(v) for v in p.get("position")]
            rpy = [float(v) for v in p.get("rpy_deg", (0.0, 0.0, 0.0))]
        except (TypeError, ValueError):
            raise Rejected("bad_args",
                           "place needs params.position [x, y, z] (m, odom) and rpy_deg [3] (deg)") from None
        try:
            placed = self.scene.place(obj, spec.template, position, rpy, self.clock.now())
        except PlacementRejected as exc:
            raise Rejected("bad_args", str(exc)) from None
        self.recorder.template(obj, placed.pose, template_boxes(self.scene, spec.template), placed.stamp)  # as perception's
        if action.request:
            self._respond(engine, action, Action.PLACE, {"object": obj})


def _level(value: Any) -> AutonomyLevel:
    try:
        return AutonomyLevel.parse(value)
    except ValueError as exc:
        raise OperatorError(str(exc)) from None
