"""Blocks: a definition (:class:`BlockSpec`, from Python or YAML) and its runtime (:class:`Block`).

A Block composes Tasks and Blocks and declares subscriptions ``source.event -> target.handler``
between them. Inside a definition ``self`` is the Block itself: ``self.start`` (and any declared
input) is a source, ``self.<outcome>`` / ``self.<event>`` a target, so a Block's outcome is an
event like any other and a Block used inside another looks exactly like a Task.

:func:`build` turns a spec into runtime elements and is also the checker: every error is a
:class:`DefinitionError` naming the file and line (YAML) or the Python line that declared it.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterator

from flight.taskforce.events import SELF, Route
from flight.taskforce.task import Element, Param, Task
from shared.operator_vocabulary import AutonomyLevel
from shared.procedure import NAME as _NAME
from shared.procedure import ProcedureError
from shared.procedure import parse_endpoint as shared_endpoint

if TYPE_CHECKING:
    from flight.taskforce.registry import Registry

__all__ = ["DefinitionError", "ChildSpec", "SubSpec", "BlockSpec", "Block", "build", "parse_endpoint"]



class DefinitionError(ValueError):
    """A Block or Task definition that cannot run; ``where`` is ``file:line``."""

    def __init__(self, message: str, where: str = "") -> None:
        self.message = message
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)


def _caller_where(depth: int = 2) -> str:
    f = sys._getframe(depth)
    return f"{f.f_code.co_filename}:{f.f_lineno}"


@dataclass
class ChildSpec:
    name: str
    type: str | type[Task] | BlockSpec  # registered name, a Task class or a spec
    params: dict[str, Any] | str = field(default_factory=dict)  # or "$name" of a dict block parameter
    timeout: float | None = None
    where: str = ""
    param_where: dict[str, str] = field(default_factory=dict)


@dataclass
class SubSpec:
    source: str
    event: str
    target: str
    handler: str
    autonomy: AutonomyLevel = AutonomyLevel.OFF
    where: str = ""


def parse_endpoint(text: str, where: str = "") -> tuple[str, str]:
    """``"element.event"`` -> ``("element", "event")``."""
    try:
        return shared_endpoint(text, where)
    except ProcedureError as exc:
        raise DefinitionError(exc.message, where) from None


@dataclass
class BlockSpec:
    """A Block definition. Build one in Python with :meth:`add` and :meth:`connect`."""

    name: str
    outcomes: tuple[str, ...] = ("succeeded", "failed")
    failures: tuple[str, ...] = ("failed", "timeout", "aborted")
    inputs: tuple[str, ...] = ()
    events: tuple[str, ...] = ()
    params: tuple[Param, ...] = ()
    children: dict[str, ChildSpec] = field(default_factory=dict)
    subscriptions: list[SubSpec] = field(default_factory=list)
    doc: str = ""
    where: str = ""

    def __post_init__(self) -> None:
        self.outcomes = tuple(self.outcomes)
        self.failures = tuple(self.failures)
        self.inputs = tuple(self.inputs)
        self.events = tuple(self.events)
        self.params = tuple(self.params)
        if not self.where:
            self.where = _caller_where(3)

    def add(self, name: str, type_: str | type[Task] | BlockSpec, *, timeout: float | None = None, **params: Any) -> BlockSpec:
        """Add a child element (a registered type name, a Task class or a BlockSpec)."""
        where = _caller_where()
        if name in self.children:
            raise DefinitionError(f"duplicate element name {name!r} in block {self.name!r}", where)
        self.children[name] = ChildSpec(name, type_, dict(params), timeout, where)
        return self

    def connect(self, source: str, target: str, *, autonomy: str | AutonomyLevel = AutonomyLevel.OFF) -> BlockSpec:
        """Subscribe ``target`` ("element.handler") to ``source`` ("element.event")."""
        where = _caller_where()
        s, e = parse_endpoint(source, where)
        t, h = parse_endpoint(target, where)
        try:
            level = AutonomyLevel.parse(autonomy)
        except ValueError as exc:
            raise DefinitionError(str(exc), where) from None
        self.subscriptions.append(SubSpec(s, e, t, h, level, where))
        return self

    def chain(self, *names: str, event: str = "done") -> BlockSpec:
        """Linear flow shorthand: ``self.start -> a.start``, ``a.<event> -> b.start``, ..."""
        prev = f"{SELF}.start"
        for n in names:
            self.connect(prev, f"{n}.start")
            prev = f"{n}.{event}"
        return self


class Block(Element):
    """The runtime of a Block: children, and routes resolved from the subscriptions."""

    kind = "block"

    def __init__(self, spec: BlockSpec) -> None:
        super().__init__()
        self.spec = spec
        self.outcomes = spec.outcomes  # type: ignore[misc]
        self.failures = spec.failures  # type: ignore[misc]
        self.events = spec.events  # type: ignore[misc]
        self.inputs = spec.inputs
        self.children: dict[str, Element] = {}
        self.routes: dict[tuple[str, str], list[Route]] = {}  # (child name | self, event) -> routes
        self.subscriptions: list[SubSpec] = []
        self.repeat_safe = True  # a Block has no code of its own

    def accepts(self) -> tuple[str, ...]:
        return ("start", *self.inputs)

    def walk(self) -> Iterator[Element]:
        yield self
        for c in self.children.values():
            yield from c.walk()


def build(
    spec: BlockSpec, name: str, registry: Registry, params: dict[str, Any] | None = None,
    *, _stack: tuple[str, ...] = (), _where: str = "",
) -> Block:
    """Instantiate ``spec`` as an element called ``name``, checking everything on the way."""
    if spec.name in _stack:
        raise DefinitionError(f"block {spec.name!r} contains itself ({' > '.join((*_stack, spec.name))})", _where or spec.where)
    values = _block_params(spec, params or {}, _where or spec.where)
    block = Block(spec)
    block.name = name
    block.type_name = spec.name
    for cname, child in spec.children.items():
        if not _NAME.match(cname) or cname == SELF:
            raise DefinitionError(f"bad element name {cname!r}", child.where)
        block.children[cname] = _build_child(child, values, registry, (*_stack, spec.name))
        block.children[cname].parent = block
    for i, sub in enumerate(spec.subscriptions):
        _add_route(block, i, sub)
    block.subscriptions = list(spec.subscriptions)
    return block


def _block_params(spec: BlockSpec, given: dict[str, Any], where: str) -> dict[str, Any]:
    declared = {p.name: p for p in spec.params}
    for k in given:
        if k not in declared:
            raise DefinitionError(f"unknown parameter {k!r} of block {spec.name!r} (known: {', '.join(declared) or 'none'})", where)
    out: dict[str, Any] = {}
    for p in spec.params:
        if p.name in given:
            try:
                out[p.name] = p.check(given[p.name])
            except ValueError as exc:
                raise DefinitionError(f"block {spec.name!r}: {exc}", where) from None
        elif p.default is not None:
            out[p.name] = p.default
        elif p.required:
            out[p.name] = _Unbound(p.name)
    return out


class _Unbound:
    """A required block parameter not given (only while checking a definition on its own)."""

    def __init__(self, name: str) -> None:
        self.name = name


def _resolve(value: Any, values: dict[str, Any], where: str) -> Any:
    """``"$name"`` anywhere in a value (in nested mappings and lists too: a step's
    ``execute_params: {slot: $slot}``) becomes the enclosing block's parameter."""
    if isinstance(value, str) and value.startswith("$"):
        key = value[1:]
        if key not in values:
            raise DefinitionError(f"{value!r} names no parameter of the enclosing block (known: {', '.join(values) or 'none'})", where)
        return values[key]
    if isinstance(value, dict):
        return {k: _resolve(v, values, where) for k, v in value.items()}
    if isinstance(value, list):
        return [_resolve(v, values, where) for v in value]
    return value


def _build_child(child: ChildSpec, values: dict[str, Any], registry: Registry, stack: tuple[str, ...]) -> Element:
    type_ = _resolve(child.type, values, child.where)
    if isinstance(type_, _Unbound):
        raise DefinitionError(f"the type of {child.name!r} comes from block parameter {type_.name!r}, which needs a default", child.where)
    if isinstance(type_, str):
        try:
            type_ = registry.lookup(type_)
        except KeyError as exc:
            raise DefinitionError(str(exc.args[0]), child.where) from None
    given = _resolve(child.params, values, child.where)
    if isinstance(given, _Unbound):
        given = {}
    if not isinstance(given, dict):
        raise DefinitionError(f"params of {child.name!r} must be a mapping, got {given!r}", child.where)
    params = {}
    for k, v in given.items():
        r = _resolve(v, values, child.param_where.get(k, child.where))
        if not isinstance(r, _Unbound):
            params[k] = r
    if child.timeout is not None and not (isinstance(child.timeout, (int, float)) and child.timeout > 0):
        raise DefinitionError(f"timeout of {child.name!r} must be a positive number of seconds, got {child.timeout!r}", child.where)
    if isinstance(type_, BlockSpec):
        element: Element = build(type_, child.name, registry, params, _stack=stack, _where=child.where)
    elif isinstance(type_, type) and issubclass(type_, Task):
        try:
            element = type_(**params)
        except ValueError as exc:
            key = next((k for k in params if f"{k!r}" in str(exc)), None)
            raise DefinitionError(f"{child.name} ({registry.name_of(type_)}): {exc}", child.param_where.get(key, child.where) if key else child.where) from None
        element.name = child.name
        element.type_name = registry.name_of(type_)
    else:
        raise DefinitionError(f"{child.name!r}: {type_!r} is neither a Task class nor a Block", child.where)
    element.timeout = float(child.timeout) if child.timeout is not None else None
    return element


def _add_route(block: Block, index: int, sub: SubSpec) -> None:
    names = ", ".join(block.children) or "none"
    # the source
    if sub.source == SELF:
        if sub.event not in block.accepts():
            raise DefinitionError(
                f"unknown event 'self.{sub.event}': block {block.type_name!r} has inputs {list(block.accepts())}", sub.where)
    elif sub.source in block.children:
        src = block.children[sub.source]
        if sub.event not in src.emits():
            raise DefinitionError(
                f"unknown event '{sub.source}.{sub.event}': {sub.source} ({src.type_name}) emits {list(src.emits())}", sub.where)
    else:
        raise DefinitionError(
            f"dangling subscription: source element {sub.source!r} is not in block {block.type_name!r} (elements: {names})", sub.where)
    # the target
    if sub.target == SELF:
        outward = (*block.outcomes, *block.events)
        if sub.handler not in outward:
            raise DefinitionError(
                f"dangling subscription: 'self.{sub.handler}' is not an outcome or event of block {block.type_name!r} {list(outward)}", sub.where)
        route = Route(index, block, sub.handler, sub.autonomy, outward=True, where=sub.where)
    elif sub.target in block.children:
        tgt = block.children[sub.target]
        if sub.handler not in tgt.accepts():
            raise DefinitionError(
                f"dangling subscription: {sub.target} ({tgt.type_name}) has no handler {sub.handler!r} (handlers: {list(tgt.accepts())})", sub.where)
        route = Route(index, tgt, sub.handler, sub.autonomy, where=sub.where)
    else:
        raise DefinitionError(
            f"dangling subscription: target element {sub.target!r} is not in block {block.type_name!r} (elements: {names})", sub.where)
    block.routes.setdefault((sub.source, sub.event), []).append(route)
