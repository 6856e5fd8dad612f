"""Blocks from YAML, checked, with the file and line of every error.

The format and its structure are :mod:`shared.procedure`'s (the ground checks procedures
with the same reading); here the structure becomes a :class:`BlockSpec`, and building it
against the registry checks types, parameters and events, so an unknown task type, an
unknown event, a dangling subscription or a bad parameter is reported as
``file:line: what is wrong``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from flight.taskforce.block import BlockSpec, ChildSpec, DefinitionError, SubSpec, build
from shared.procedure import ProcedureDoc, ProcedureError, parse_procedure

if TYPE_CHECKING:
    from flight.taskforce.registry import Registry

__all__ = ["load_spec", "load_block", "parse_spec", "spec_of"]


def parse_spec(text: str, file: str, name: str) -> BlockSpec:
    """A BlockSpec from YAML text (structure checked; types and events are checked by build)."""
    try:
        return spec_of(parse_procedure(text, file, name), file)
    except ProcedureError as exc:
        raise DefinitionError(exc.message, exc.where) from None


def spec_of(doc: ProcedureDoc, file: str) -> BlockSpec:
    """The BlockSpec of a parsed procedure (each part keeps its ``file:line``)."""
    spec = BlockSpec(doc.name, doc=doc.doc, outcomes=doc.outcomes, inputs=doc.inputs, events=doc.events,
                     params=doc.params, where=f"{file}:{doc.line}")
    if doc.failures is not None:
        spec.failures = doc.failures
    for name, child in doc.children.items():
        spec.children[name] = ChildSpec(name, child.type, child.params, child.timeout, f"{file}:{child.line}",
                                        {k: f"{file}:{line}" for k, line in child.param_lines.items()})
    spec.subscriptions = [SubSpec(s.source, s.event, s.target, s.handler, s.autonomy, f"{file}:{s.line}")
                          for s in doc.subscriptions]
    return spec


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
