"""Element events (what a Task or Block emits inside the engine) and the routes a Block resolves
them to (after FlexBE); a route carries the autonomy level
(:class:`shared.operator_vocabulary.AutonomyLevel`) its transition needs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from shared.operator_vocabulary import AutonomyLevel
from shared.procedure import SELF  # inside a Block definition: the Block itself (its inputs as sources, its outcomes as targets)

if TYPE_CHECKING:
    from flight.taskforce.task import Element

__all__ = ["ElementEvent", "Route", "SELF"]


@dataclass(slots=True)
class ElementEvent:
    """A named event from an element, with a small payload. ``seq`` orders all events. It stays on
    board: the downlink reports the ones the ground needs as :class:`shared.protocol.Event`."""

    seq: int
    source: str  # path of the emitting element
    name: str
    payload: dict[str, Any] = field(default_factory=dict)
    t: float = 0.0


@dataclass(slots=True)
class Route:
    """One resolved subscription: deliver to ``target``'s ``handler``.

    ``outward`` routes re-emit the event as the Block's own event (target is the Block, the
    handler an outcome or declared event); inward ones call the child's handler."""

    index: int  # position in the owning Block's subscription list (journal key)
    target: Element
    handler: str
    autonomy: AutonomyLevel = AutonomyLevel.OFF
    outward: bool = False
    where: str = ""
