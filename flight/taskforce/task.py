"""The Task: the unit of code of TaskForce, with an explicit life (after py_trees' Behaviour).

A Task never blocks and never calls another Task. The engine drives it:

* ``on_start(event)`` -- a ``start`` event arrived (the Task becomes RUNNING);
* ``update()`` -- called once per engine tick while RUNNING; returns ``None`` (still running)
  or one of the Task's ``outcomes`` (the Task ends; the outcome is emitted as an event);
* ``on_terminate(state)`` -- the Task ended, for any reason (outcome, abort, skip, timeout);
* ``on_pause()`` / ``on_resume()`` -- the operator paused or resumed it (stop the arm here);
* ``on_restore(event)`` -- the flight process was killed while it ran and has started again
  (a Task that overrides it says how it resumes; see :mod:`flight.taskforce.restore`);
* handler methods marked with :func:`handler` -- other elements' events routed to it by its Block.

A Task talks to the rest only through ``self.emit(event, **payload)`` (declared ``events``),
its outcome, ``self.request_help(...)``, ``self.remember(...)`` (its own journaled memory that
survives a crash) and ``self.step_memory`` (the engine's memory of what steps learned for
later ones, journaled too).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, ClassVar

from shared.operator_vocabulary import DEFAULT_RESPONSES, Action
from shared.params import Param
from shared.states import ElementState

if TYPE_CHECKING:
    from flight.taskforce.block import Block
    from flight.taskforce.engine import Engine
    from flight.taskforce.events import ElementEvent
    from flight.taskforce.help import PendingHelp

__all__ = ["Param", "Element", "Task", "handler", "RUNNING", "STANDARD_EVENTS"]

RUNNING = None  # what update() returns while the Task is still working
STANDARD_EVENTS = ("timeout", "aborted", "error")  # every element may emit these (error: its code raised)


def handler(name: str | None = None) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Mark a method as an event handler (``@handler("plan_failed")``); it takes the ElementEvent."""

    def mark(fn: Callable[..., Any]) -> Callable[..., Any]:
        fn.__tf_handler__ = name or fn.__name__  # type: ignore[attr-defined]
        return fn

    return mark


class Element:
    """What Tasks and Blocks share: a name and dotted path in the tree, a state, an engine."""

    kind: ClassVar[str] = "element"
    outcomes: ClassVar[tuple[str, ...]] = ("done",)
    failures: ClassVar[tuple[str, ...]] = ("failed", "timeout", "aborted")
    events: ClassVar[tuple[str, ...]] = ()
    repeat_safe: ClassVar[bool] = True

    def __init__(self) -> None:
        self.name = ""
        self.path = ""
        self.eid = 0
        self.type_name = ""
        self.parent: Block | None = None
        self.state = ElementState.IDLE
        self.engine: Engine | None = None
        self.timeout: float | None = None
        self.start_event: ElementEvent | None = None
        self.outcome: str | None = None
        self._before_pause: ElementState | None = None
        self._confirm_wait = False  # WAITING_OPERATOR because an autonomy hold keeps its start back

    # ---- what the Block and the loader ask of any element
    def emits(self) -> tuple[str, ...]:
        """Every event name this element can emit (outcomes, declared events, standard ones)."""
        return tuple(dict.fromkeys((*self.outcomes, *self.events, *STANDARD_EVENTS)))

    def accepts(self) -> tuple[str, ...]:
        """Every handler name an event can be routed to."""
        return ("start",)

    def success_outcome(self) -> str:
        """The outcome a skip reports: the first outcome that is not a failure."""
        for o in self.outcomes:
            if o not in self.failures:
                return o
        return self.outcomes[0]

    def state_for(self, outcome: str) -> ElementState:
        return ElementState.FAILED if outcome in self.failures else ElementState.SUCCEEDED

    def walk(self):  # noqa: ANN201 - generator of Elements
        yield self

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.path or self.name} {self.state.name}>"


class Task(Element):
    """Subclass this (and register it with ``@register_task("name")``) to write a Task."""

    kind = "task"
    params: ClassVar[tuple[Param, ...]] = ()
    doc: ClassVar[str] = ""
    _handlers: ClassVar[dict[str, str]] = {}

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        handlers = dict(getattr(cls, "_handlers", {}))
        for attr, fn in vars(cls).items():
            name = getattr(fn, "__tf_handler__", None)
            if name is not None:
                if name == "start":
                    raise TypeError(f"{cls.__name__}: 'start' is the standard handler; override on_start")
                handlers[name] = attr
        cls._handlers = handlers
        cls._ticks = cls.update is not Task.update
        cls.restores = cls.on_restore is not Task.on_restore

    _ticks: ClassVar[bool] = False
    restores: ClassVar[bool] = False  # it overrides on_restore

    def __init__(self, **params: Any) -> None:
        super().__init__()
        self.p: dict[str, Any] = {}
        self.memory: dict[str, Any] = {}
        self.configure(params)

    def configure(self, params: dict[str, Any]) -> None:
        """Check and set the parameters (defaults filled in); ValueError on a bad one."""
        declared = {p.name: p for p in self.params}
        for key in params:
            if key not in declared:
                known = ", ".join(declared) or "none"
                raise ValueError(f"unknown parameter {key!r} (known: {known})")
        values: dict[str, Any] = {}
        for p in self.params:
            if p.name in params:
                values[p.name] = p.check(params[p.name])
            elif p.required:
                raise ValueError(f"parameter {p.name!r} is required")
            else:
                values[p.name] = p.default
        self.p = values

    def accepts(self) -> tuple[str, ...]:
        return ("start", *self._handlers)

    # ---- lifecycle hooks (override)
    def setup(self) -> None:
        """Once, when the tree is built (acquire resources that last the whole run)."""

    def on_start(self, event: ElementEvent) -> str | None:
        """A start event arrived. Return an outcome to finish at once, or None to run."""
        return None

    def update(self) -> str | None:
        """One tick of work. Return None while running, or an outcome."""
        return None

    def on_terminate(self, state: ElementState) -> None:
        """The Task ended (any reason): stop what it started."""

    def on_pause(self) -> None:
        """The operator paused the Task: hold still."""

    def on_resume(self) -> None:
        """The operator resumed the Task: continue from where it stopped."""

    def on_restore(self, event: ElementEvent) -> str | None:
        """The flight process was killed while this Task ran (it is RUNNING again, ``event`` its
        last start, ``self.memory`` as journaled). Override it in a Task that can tell how to go
        on better than by starting over (end failed so its watcher plans again; keep a count);
        return like :meth:`on_start`. Without it a repeat-safe Task starts again and any other
        asks the operator."""
        return None

    def on_help_response(self, request: PendingHelp, response: str, data: dict[str, Any]) -> None:
        """The operator answered this Task's help request. The default handles the generic cases."""
        eng = self._eng()
        if response in (Action.RETRY, Action.ADJUST, Action.PLACE):
            eng.retry(self.path, data=data)
        elif response == Action.SKIP:
            eng.skip(self.path)
        elif response == Action.ABORT:
            eng.abort(self.parent.path if self.parent is not None else self.path)

    # ---- what a Task may do
    def emit(self, event: str, **payload: Any) -> None:
        """Emit one of the declared events (or an outcome without ending: not allowed)."""
        if event not in self.events:
            raise ValueError(f"{self.path}: {event!r} is not a declared event of {type(self).__name__} {self.events}")
        self._eng().emit(self, event, payload)

    def finish(self, outcome: str, **payload: Any) -> None:
        """End now with ``outcome`` (from a handler; ``update`` can just return it)."""
        self._eng().finish(self, outcome, payload)

    def request_help(
        self,
        reason: str,
        *,
        context: dict[str, Any] | None = None,
        responses: tuple[str, ...] = DEFAULT_RESPONSES,
        pause: str | None = None,
        about: str | None = None,
    ) -> PendingHelp:
        """Ask the operator; the Task waits (WAITING_OPERATOR) until answered.

        ``pause``: a path to pause while waiting (e.g. the enclosing block); ``about``: the
        element the request is about (default: this Task)."""
        return self._eng().request_help(self, reason, context or {}, responses, pause=pause, about=about)

    def remember(self, **values: Any) -> None:
        """Keep values in ``self.memory`` and in the journal (restored after a crash)."""
        self.memory.update(values)
        self._eng().journal_memory(self, values)

    @property
    def now(self) -> float:
        return self._eng().clock.now()

    @property
    def step_memory(self) -> Any:
        """The engine's step memory (its type is the library's, e.g.
        :class:`flight.task_library.memory.StepMemory`), or None if the engine was given none."""
        return self._eng().memory

    @property
    def services(self) -> Any:
        """What the engine was given for library Tasks (the robot, perception, planning)."""
        return self._eng().services

    def _eng(self) -> Engine:
        if self.engine is None:
            raise RuntimeError(f"task {self.name!r} is not attached to an engine")
        return self.engine
