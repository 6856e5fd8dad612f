"""Blocks from YAML, checked, with the file and line of every error.

The file is read with PyYAML's ``compose`` (nodes keep their marks), so a duplicate key, an
unknown task type, an unknown event, a dangling subscription or a bad parameter is reported
as ``file:line: what is wrong``. The format::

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
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from flight.taskforce.block import BlockSpec, ChildSpec, DefinitionError, SubSpec, build, parse_endpoint
from flight.taskforce.task import Param
from shared.operator_vocabulary import AutonomyLevel

if TYPE_CHECKING:
    from flight.taskforce.registry import Registry

__all__ = ["load_spec", "load_block", "parse_spec"]

_TOP = {"block", "doc", "outcomes", "failures", "inputs", "events", "params", "children", "subscriptions"}
_CHILD = {"type", "params", "timeout"}
_SUB = {"on", "call", "autonomy"}
_PARAM = {"type", "default", "range", "choices", "doc", "required"}


class _Ctx:
    def __init__(self, file: str) -> None:
        self.file = file
        self._ctor = yaml.SafeLoader("")

    def where(self, node: Node) -> str:
        return f"{self.file}:{node.start_mark.line + 1}"

    def err(self, node: Node, msg: str) -> DefinitionError:
        return DefinitionError(msg, self.where(node))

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


def parse_spec(text: str, file: str, name: str) -> BlockSpec:
    """A BlockSpec from YAML text (structure checked; types and events are checked by build)."""
    ctx = _Ctx(file)
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        ctx_mark = getattr(exc, "context_mark", None)
        where = f"{file}:{mark.line + 1}" if mark else file
        since = f" (in what starts at line {ctx_mark.line + 1})" if ctx_mark and mark and ctx_mark.line != mark.line else ""
        raise DefinitionError(f"not valid YAML: {getattr(exc, 'problem', exc)}{since}", where) from None
    if root is None:
        raise DefinitionError("empty block definition", f"{file}:1")
    top = ctx.mapping(root, "block definition", _TOP)
    spec = BlockSpec(name, where=ctx.where(root))
    if "block" in top:
        declared = ctx.value(top["block"][1])
        if declared != name:
            raise ctx.err(top["block"][1], f"block name {declared!r} differs from the file name {name!r}")
    if "doc" in top:
        spec.doc = str(ctx.value(top["doc"][1]))
    for key in ("outcomes", "failures", "inputs", "events"):
        if key in top:
            setattr(spec, key, ctx.names(top[key][1], key))
    if not spec.outcomes:
        raise ctx.err(root, "a block needs at least one outcome")
    if "params" in top:
        spec.params = tuple(_param(ctx, k, v) for k, v in ctx.mapping(top["params"][1], "params").values())
    if "children" in top:
        for key, (knode, vnode) in ctx.mapping(top["children"][1], "children").items():
            spec.children[key] = _child(ctx, key, knode, vnode)
    if "subscriptions" in top:
        subs = top["subscriptions"][1]
        if not isinstance(subs, SequenceNode):
            raise ctx.err(subs, "subscriptions must be a list")
        spec.subscriptions = [_sub(ctx, n) for n in subs.value]
    return spec


def _param(ctx: _Ctx, knode: Node, vnode: Node) -> Param:
    name = ctx.value(knode)
    fields = {k: ctx.value(v) for k, (_, v) in ctx.mapping(vnode, f"parameter {name!r}", _PARAM).items()}
    try:
        ptype = Param.type_from_name(fields.get("type", "any"))
        rng = fields.get("range")
        if rng is not None and (not isinstance(rng, list) or len(rng) != 2):
            raise ValueError(f"range of {name!r} must be [low, high]")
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


def _child(ctx: _Ctx, key: str, knode: Node, vnode: Node) -> ChildSpec:
    where = ctx.where(knode)
    if isinstance(vnode, ScalarNode):
        return ChildSpec(key, str(ctx.value(vnode)), where=where)
    fields = ctx.mapping(vnode, f"element {key!r}", _CHILD)
    if "type" not in fields:
        raise ctx.err(vnode, f"element {key!r} has no type")
    child = ChildSpec(key, str(ctx.value(fields["type"][1])), where=where)
    if "params" in fields and isinstance(fields["params"][1], ScalarNode):
        child.params = ctx.value(fields["params"][1])  # "$name": a dict parameter of the block
    elif "params" in fields:
        for pk, (pknode, pvnode) in ctx.mapping(fields["params"][1], f"params of {key!r}").items():
            child.params[pk] = ctx.value(pvnode)
            child.param_where[pk] = ctx.where(pknode)
    if "timeout" in fields:
        child.timeout = ctx.value(fields["timeout"][1])
    return child


def _sub(ctx: _Ctx, node: Node) -> SubSpec:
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
        raise DefinitionError(str(exc), where) from None
    return SubSpec(s, e, t, h, autonomy, where)


def load_spec(path: str | Path, registry: Registry | None = None, *, check: bool = True) -> BlockSpec:
    """Read and check a Block file; the Block is named by the file stem."""
    from flight.taskforce.registry import REGISTRY

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DefinitionError(f"cannot read block file: {exc.strerror}", str(path)) from None
    spec = parse_spec(text, str(path), path.stem)
    if check:
        build(spec, spec.name, registry or REGISTRY)
    return spec


def load_block(path: str | Path, registry: Registry | None = None, **params: Any):  # noqa: ANN201
    """Read, check and instantiate a Block file (the root element of an Engine)."""
    from flight.taskforce.registry import REGISTRY

    reg = registry or REGISTRY
    spec = load_spec(path, reg, check=False)
    return build(spec, spec.name, reg, params)
