"""Procedures as data: a Block file read with the line of every part, and checked against the
flight's library manifest.

A procedure is a Block in the TaskForce YAML format (the flight's built-in missions are such
files)::

    doc: Remove the CTB from the rack
    outcomes: [succeeded, failed]          # default [succeeded, failed]
    inputs: [adjust]                       # extra handlers besides start (optional)
    events: [progress]                     # extra outward events (optional)
    params:                                # block parameters, used as "$name" below
      side: {type: str, default: right, choices: [left, right]}
    children:
      approach: {type: move_to, params: {pose: stow}, timeout: 30}
      plan: plan_arm                       # shorthand: just the type
    subscriptions:
      - self.start -> approach.start
      - approach.done -> plan.start @high  # "@level": wait for the operator below that autonomy
      - {on: plan.failed, call: watcher.plan_failed, autonomy: low}

:func:`parse_procedure` reads its structure with PyYAML's ``compose`` (nodes keep their
marks), refusing the first malformed part with its line (:class:`ProcedureError`). The
flight builds its Blocks from that (its loader then checks types and events against its own
library). :func:`check_procedure` checks a parsed procedure against a :class:`Manifest` (the
library as the flight describes it) and returns every problem with its line and field, so the
ground can name them all before anything is signed; the flight checks an uplinked procedure
again, the same way and by building it, and refuses it whole if anything is wrong.
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import msgpack
import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from shared import values
from shared.operator_vocabulary import AutonomyLevel
from shared.params import Param

__all__ = ["ChildDecl", "ElementInfo", "Issue", "MANIFEST_VERSION", "Manifest", "ManifestError", "ProcedureDoc",
           "ProcedureError", "SELF", "SubDecl", "check_procedure", "parse_endpoint", "parse_procedure"]

SELF = "self"
MANIFEST_VERSION = 1
MAX_MANIFEST_BYTES = 256 * 1024  # a compressed manifest larger than this is not the flight's
MAX_PROCEDURE_BYTES = 64 * 1024  # a procedure file larger than this is not a procedure
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TOP = {"block", "doc", "outcomes", "failures", "inputs", "events", "params", "children", "subscriptions"}
_CHILD = {"type", "params", "timeout"}
_SUB = {"on", "call", "autonomy"}
_PARAM = {"type", "default", "range", "choices", "doc", "required"}


class ProcedureError(ValueError):
    """A malformed procedure: ``where`` is ``file:line``."""

    def __init__(self, message: str, where: str) -> None:
        super().__init__(f"{where}: {message}")
        self.message = message
        self.where = where


@dataclass(frozen=True)
class Issue:
    """One problem of a procedure: its line, the field it is in, what is wrong."""

    line: int
    field: str
    message: str

    def render(self, file: str) -> str:
        return f"{file}:{self.line}: {self.field}: {self.message}"


@dataclass
class ChildDecl:
    name: str
    type: str  # a type name, or "$param"
    line: int
    params: Any = field(default_factory=dict)  # a mapping, or "$param" (a dict parameter of the block)
    param_lines: dict[str, int] = field(default_factory=dict)
    timeout: Any = None


@dataclass(frozen=True)
class SubDecl:
    source: str
    event: str
    target: str
    handler: str
    autonomy: AutonomyLevel
    line: int


@dataclass
class ProcedureDoc:
    """A Block file's structure, each part with its line."""

    name: str
    line: int = 1
    doc: str = ""
    outcomes: tuple[str, ...] = ("succeeded", "failed")
    failures: tuple[str, ...] | None = None  # None: the engine's default
    inputs: tuple[str, ...] = ()
    events: tuple[str, ...] = ()
    params: tuple[Param, ...] = ()
    param_lines: dict[str, int] = field(default_factory=dict)
    children: dict[str, ChildDecl] = field(default_factory=dict)
    subscriptions: list[SubDecl] = field(default_factory=list)


def parse_endpoint(text: str, where: str) -> tuple[str, str]:
    """``element.event`` -> (element, event)."""
    parts = text.strip().split(".") if isinstance(text, str) else []
    if len(parts) != 2 or not all(NAME.match(p) for p in parts):
        raise ProcedureError(f"expected 'element.event', got {text!r}", where)
    return parts[0], parts[1]


class _Ctx:
    def __init__(self, file: str) -> None:
        self.file = file
        self._ctor = yaml.SafeLoader("")

    def line(self, node: Node) -> int:
        return node.start_mark.line + 1

    def where(self, node: Node) -> str:
        return f"{self.file}:{self.line(node)}"

    def err(self, node: Node, msg: str) -> ProcedureError:
        return ProcedureError(msg, self.where(node))

    def value(self, node: Node) -> Any:
        """Plain Python value of a node (no anchors across documents, safe types only)."""
        if isinstance(node, ScalarNode):
            return self._ctor.construct_object(node, deep=True)
        if isinstance(node, SequenceNode):
            return [self.value(n) for n in node.value]
        if isinstance(node, MappingNode):
            return {k: self.value(v) for k, (_, v) in self.mapping(node).items()}
        raise self.err(node, f"unsupported YAML node {node.tag}")

    def mapping(self, node: Node, what: str = "mapping", allowed: set[str] | None = None) -> dict[str, tuple[Node, Node]]:
        if not isinstance(node, MappingNode):
            raise self.err(node, f"expected a {what}")
        out: dict[str, tuple[Node, Node]] = {}
        for k, v in node.value:
            key = k.value if isinstance(k, ScalarNode) else self.value(k)  # raw text: YAML 1.1 reads 'on' as true
            if not isinstance(key, str):
                raise self.err(k, f"keys of the {what} must be text, got {key!r}")
            if key in out:
                raise self.err(k, f"duplicate name {key!r} in the {what} (first at line {out[key][0].start_mark.line + 1})")
            if allowed is not None and key not in allowed:
                raise self.err(k, f"unknown key {key!r} in the {what} (allowed: {', '.join(sorted(allowed))})")
            out[key] = (k, v)
        return out

    def names(self, node: Node, what: str) -> tuple[str, ...]:
        v = self.value(node)
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise self.err(node, f"{what} must be a list of names")
        if len(set(v)) != len(v):
            raise self.err(node, f"duplicate name in {what}: {v}")
        return tuple(v)


def parse_procedure(text: str, file: str, name: str) -> ProcedureDoc:
    """A procedure's structure from YAML text; :class:`ProcedureError` at its first malformed part."""
    ctx = _Ctx(file)
    if len(text.encode("utf-8", "surrogatepass")) > MAX_PROCEDURE_BYTES:
        raise ProcedureError(f"larger than {MAX_PROCEDURE_BYTES // 1024} KB", f"{file}:1")
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        ctx_mark = getattr(exc, "context_mark", None)
        where = f"{file}:{mark.line + 1}" if mark else file
        since = f" (in what starts at line {ctx_mark.line + 1})" if ctx_mark and mark and ctx_mark.line != mark.line else ""
        raise ProcedureError(f"not valid YAML: {getattr(exc, 'problem', exc)}{since}", where) from None
    if root is None:
        raise ProcedureError("empty block definition", f"{file}:1")
    top = ctx.mapping(root, "block definition", _TOP)
    doc = ProcedureDoc(name, line=ctx.line(root))
    if "block" in top:
        declared = ctx.value(top["block"][1])
        if declared != name:
            raise ctx.err(top["block"][1], f"block name {declared!r} differs from the file name {name!r}")
    if "doc" in top:
        doc.doc = str(ctx.value(top["doc"][1]))
    for key in ("outcomes", "failures", "inputs", "events"):
        if key in top:
            setattr(doc, key, ctx.names(top[key][1], key))
    if not doc.outcomes:
        raise ctx.err(root, "a block needs at least one outcome")
    if "params" in top:
        params = []
        for knode, vnode in ctx.mapping(top["params"][1], "params").values():
            params.append(_param(ctx, knode, vnode))
            doc.param_lines[params[-1].name] = ctx.line(knode)
        doc.params = tuple(params)
    if "children" in top:
        for key, (knode, vnode) in ctx.mapping(top["children"][1], "children").items():
            doc.children[key] = _child(ctx, key, knode, vnode)
    if "subscriptions" in top:
        subs = top["subscriptions"][1]
        if not isinstance(subs, SequenceNode):
            raise ctx.err(subs, "subscriptions must be a list")
        doc.subscriptions = [_sub(ctx, n) for n in subs.value]
    return doc


def _param(ctx: _Ctx, knode: Node, vnode: Node) -> Param:
    name = ctx.value(knode)
    fields = {k: ctx.value(v) for k, (_, v) in ctx.mapping(vnode, f"parameter {name!r}", _PARAM).items()}
    try:
        ptype = Param.type_from_name(fields.get("type", "any"))
        rng = fields.get("range")
        if rng is not None:
            values.numbers(rng, "range", 2)
        choices = fields.get("choices")
        p = Param(name, ptype, fields.get("default"), tuple(rng) if rng else None,
                  tuple(choices) if choices else None, str(fields.get("doc", "")), bool(fields.get("required", False)))
        if p.default is not None:
            p.check(p.default)
        elif not p.required:
            raise ValueError(f"block parameter {name!r} needs a default or 'required: true'")
    except ValueError as exc:
        raise ctx.err(vnode, f"bad parameter declaration: {exc}") from None
    return p


def _child(ctx: _Ctx, key: str, knode: Node, vnode: Node) -> ChildDecl:
    line = ctx.line(knode)
    if isinstance(vnode, ScalarNode):
        return ChildDecl(key, str(ctx.value(vnode)), line)
    fields = ctx.mapping(vnode, f"element {key!r}", _CHILD)
    if "type" not in fields:
        raise ctx.err(vnode, f"element {key!r} has no type")
    child = ChildDecl(key, str(ctx.value(fields["type"][1])), line)
    if "params" in fields and isinstance(fields["params"][1], ScalarNode):
        child.params = ctx.value(fields["params"][1])  # "$name": a dict parameter of the block
    elif "params" in fields:
        for pk, (pknode, pvnode) in ctx.mapping(fields["params"][1], f"params of {key!r}").items():
            child.params[pk] = ctx.value(pvnode)
            child.param_lines[pk] = ctx.line(pknode)
    if "timeout" in fields:
        child.timeout = ctx.value(fields["timeout"][1])
    return child


def _sub(ctx: _Ctx, node: Node) -> SubDecl:
    where = ctx.where(node)
    level: Any = AutonomyLevel.OFF
    if isinstance(node, ScalarNode):
        text = str(ctx.value(node))
        if "->" not in text:
            raise ctx.err(node, f"a subscription reads 'source.event -> target.handler [@level]', got {text!r}")
        left, right = (s.strip() for s in text.split("->", 1))
        if "@" in right:
            right, level = (s.strip() for s in right.split("@", 1))
    else:
        fields = ctx.mapping(node, "subscription", _SUB)
        for k in ("on", "call"):
            if k not in fields:
                raise ctx.err(node, f"a subscription needs '{k}'")
        left, right = str(ctx.value(fields["on"][1])), str(ctx.value(fields["call"][1]))
        if "autonomy" in fields:
            anode = fields["autonomy"][1]
            level = anode.value if isinstance(anode, ScalarNode) and anode.tag.endswith(":bool") else ctx.value(anode)
    s, e = parse_endpoint(left, where)
    t, h = parse_endpoint(right, where)
    try:
        autonomy = AutonomyLevel.parse(level)
    except ValueError as exc:
        raise ProcedureError(str(exc), where) from None
    return SubDecl(s, e, t, h, autonomy, ctx.line(node))


# ------------------------------------------------------------------------------- the manifest
class ManifestError(ValueError):
    """A library manifest that is not one (malformed, too large, another version)."""


@dataclass(frozen=True)
class ElementInfo:
    """One library entry as a procedure may use it: what it emits and accepts, its params."""

    name: str
    kind: str  # "task" or "block"
    doc: str
    emits: tuple[str, ...]
    accepts: tuple[str, ...]
    params: dict[str, Param]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "doc": self.doc, "emits": list(self.emits), "accepts": list(self.accepts),
                "params": {n: p.to_dict() for n, p in self.params.items()}}


@dataclass(frozen=True)
class Manifest:
    """The flight's library: every Task and Block a procedure may name."""

    elements: dict[str, ElementInfo]
    version: int = MANIFEST_VERSION

    def encode(self) -> bytes:
        """Compact bytes for the downlink (msgpack, deflated)."""
        body = {"version": self.version, "elements": {n: e.to_dict() for n, e in self.elements.items()}}
        return zlib.compress(msgpack.packb(body, use_bin_type=True), 9)

    @staticmethod
    def decode(data: bytes) -> Manifest:
        """A manifest from :meth:`encode`'s bytes; :class:`ManifestError` naming what is wrong."""
        if not isinstance(data, bytes) or len(data) > MAX_MANIFEST_BYTES:
            raise ManifestError(f"a manifest is at most {MAX_MANIFEST_BYTES // 1024} KB of bytes")
        try:
            inflater = zlib.decompressobj()
            raw = inflater.decompress(data, 16 * MAX_MANIFEST_BYTES)
            if inflater.unconsumed_tail:
                raise ManifestError("the manifest inflates beyond its limit")
            body = msgpack.unpackb(raw, raw=False, strict_map_key=True)
        except (zlib.error, ValueError, msgpack.ExtraData, msgpack.FormatError, msgpack.StackError) as exc:
            raise ManifestError(f"not a manifest: {exc}") from None
        return Manifest.from_dict(body)

    @staticmethod
    def from_dict(body: Any) -> Manifest:
        if not isinstance(body, dict) or body.get("version") != MANIFEST_VERSION:
            raise ManifestError(f"manifest version must be {MANIFEST_VERSION}")
        raw = body.get("elements")
        if not isinstance(raw, dict):
            raise ManifestError("manifest.elements must be a mapping")
        elements = {}
        for name, e in raw.items():
            try:
                if not isinstance(name, str) or not isinstance(e, dict) or e.get("kind") not in ("task", "block"):
                    raise ValueError("must be {kind: task|block, doc, emits, accepts, params}")
                lists = [e.get(k) for k in ("emits", "accepts")]
                if not all(isinstance(v, list) and all(isinstance(x, str) for x in v) for v in lists):
                    raise ValueError("emits and accepts must be lists of names")
                params = e.get("params")
                if not isinstance(params, dict):
                    raise ValueError("params must be a mapping")
                elements[name] = ElementInfo(name, e["kind"], str(e.get("doc", "")), tuple(lists[0]), tuple(lists[1]),
                                             {str(n): Param.from_dict(str(n), p) for n, p in params.items()})
            except ValueError as exc:
                raise ManifestError(f"manifest.elements.{name}: {exc}") from None
        return Manifest(elements)


# ------------------------------------------------------------------------------- the check
def check_procedure(doc: ProcedureDoc, manifest: Manifest) -> list[Issue]:
    """Every problem of ``doc`` against ``manifest``: unknown types, params and events, values
    out of their type or range, missing required params, dangling subscriptions."""
    issues: list[Issue] = []
    declared = {p.name: p for p in doc.params}
    kinds: dict[str, ElementInfo | None] = {}
    for name, child in doc.children.items():
        kinds[name] = None
        where = f"children.{name}"
        if not NAME.match(name) or name == SELF:
            issues.append(Issue(child.line, where, f"bad element name {name!r}"))
        if isinstance(child.type, str) and child.type.startswith("$"):
            issues.extend(_ref_issues(child.type, declared, child.line, f"{where}.type"))
            continue
        info = manifest.elements.get(child.type)
        if info is None:
            issues.append(Issue(child.line, f"{where}.type", f"unknown task type {child.type!r} "
                                f"(known: {', '.join(sorted(manifest.elements))})"))
            continue
        kinds[name] = info
        issues.extend(_child_issues(child, info, declared))
        if child.timeout is not None and not (isinstance(child.timeout, (int, float)) and not isinstance(child.timeout, bool)
                                              and child.timeout > 0):
            issues.append(Issue(child.line, f"{where}.timeout", f"must be a positive number of seconds, got {child.timeout!r}"))
    for i, sub in enumerate(doc.subscriptions):
        issues.extend(_sub_issues(doc, kinds, sub, f"subscriptions[{i}]"))
    return issues


def _refs(value: Any) -> Iterator[str]:
    if isinstance(value, str) and value.startswith("$"):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _refs(v)
    elif isinstance(value, list):
        for v in value:
            yield from _refs(v)


def _ref_issues(value: Any, declared: dict[str, Param], line: int, where: str) -> list[Issue]:
    return [Issue(line, where, f"{ref!r} names no parameter of the block (known: {', '.join(declared) or 'none'})")
            for ref in _refs(value) if ref[1:] not in declared]


def _child_issues(child: ChildDecl, info: ElementInfo, declared: dict[str, Param]) -> list[Issue]:
    where = f"children.{child.name}.params"
    if isinstance(child.params, str):
        return _ref_issues(child.params, declared, child.line, where)
    if not isinstance(child.params, dict):
        return [Issue(child.line, where, f"must be a mapping, got {child.params!r}")]
    issues = []
    for key, value in child.params.items():
        line = child.param_lines.get(key, child.line)
        spec = info.params.get(key)
        if spec is None:
            issues.append(Issue(line, f"{where}.{key}", f"{info.name} has no parameter {key!r} "
                                f"(known: {', '.join(info.params) or 'none'})"))
            continue
        refs = list(_refs(value))
        if refs:
            issues.extend(_ref_issues(value, declared, line, f"{where}.{key}"))
            if value == refs[0] and value[1:] in declared and declared[value[1:]].default is not None:
                value = declared[value[1:]].default  # a whole-value reference: the block's default must fit
            else:
                continue
        try:
            spec.check(value)
        except ValueError as exc:
            issues.append(Issue(line, f"{where}.{key}", str(exc)))
    missing = [p for n, p in info.params.items() if p.required and p.default is None and n not in child.params]
    issues.extend(Issue(child.line, where, f"{info.name} needs parameter {p.name!r}") for p in missing)
    return issues


def _sub_issues(doc: ProcedureDoc, kinds: dict[str, ElementInfo | None], sub: SubDecl, where: str) -> list[Issue]:
    names = ", ".join(doc.children) or "none"
    issues = []
    if sub.source == SELF:
        if sub.event not in ("start", *doc.inputs):
            issues.append(Issue(sub.line, where, f"unknown event 'self.{sub.event}': the block has inputs "
                                f"{['start', *doc.inputs]}"))
    elif sub.source not in doc.children:
        issues.append(Issue(sub.line, where, f"dangling subscription: source element {sub.source!r} is not in the "
                            f"block (elements: {names})"))
    elif (info := kinds[sub.source]) is not None and sub.event not in info.emits:
        issues.append(Issue(sub.line, where, f"unknown event '{sub.source}.{sub.event}': {sub.source} ({info.name}) "
                            f"emits {list(info.emits)}"))
    if sub.target == SELF:
        outward = (*doc.outcomes, *doc.events)
        if sub.handler not in outward:
            issues.append(Issue(sub.line, where, f"dangling subscription: 'self.{sub.handler}' is not an outcome or "
                                f"event of the block {list(outward)}"))
    elif sub.target not in doc.children:
        issues.append(Issue(sub.line, where, f"dangling subscription: target element {sub.target!r} is not in the "
                            f"block (elements: {names})"))
    elif (info := kinds[sub.target]) is not None and sub.handler not in info.accepts:
        issues.append(Issue(sub.line, where, f"dangling subscription: {sub.target} ({info.name}) has no handler "
                            f"{sub.handler!r} (handlers: {list(info.accepts)})"))
    return issues
