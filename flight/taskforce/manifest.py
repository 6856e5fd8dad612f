"""The library as the ground sees it: every Task and Block a procedure may name, with what it
emits, what it accepts and its parameters (types, defaults, ranges), as a
:class:`shared.procedure.Manifest` (sent down compactly on request)."""

from __future__ import annotations

from flight.taskforce.block import BlockSpec
from flight.taskforce.registry import Registry
from flight.taskforce.task import STANDARD_EVENTS
from shared.procedure import ElementInfo, Manifest

__all__ = ["library_manifest"]


def _first_line(text: str | None) -> str:
    return (text or "").strip().split("\n")[0].strip()


def library_manifest(registry: Registry) -> Manifest:
    """Every entry of ``registry`` (its parents' too)."""
    elements = {}
    for name in registry.names():
        entry = registry.lookup(name)
        if isinstance(entry, BlockSpec):
            elements[name] = ElementInfo(name, "block", _first_line(entry.doc),
                                         tuple(dict.fromkeys((*entry.outcomes, *entry.events, *STANDARD_EVENTS))),
                                         ("start", *entry.inputs), {p.name: p for p in entry.params})
        else:
            elements[name] = ElementInfo(name, "task", _first_line(entry.doc or entry.__doc__),
                                         tuple(dict.fromkeys((*entry.outcomes, *entry.events, *STANDARD_EVENTS))),
                                         ("start", *entry._handlers), {p.name: p for p in entry.params})
    return Manifest(elements)
