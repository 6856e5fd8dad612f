"""Events, the routes a Block resolves them to, and autonomy levels (after FlexBE)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from flight.taskforce.task import Element

__all__ = ["Event", "Route", "Autonomy", "SELF"]

SELF = "self"  # inside a Block definition: the Block itself (its inputs as sources, its outcomes as targets)


class Autonomy(IntEnum):
    """FlexBE's levels. A subscription marked with level L fires by itself only while the
    engine's level is above L; at or below it the event waits for the operator's confirm.
    OFF marks (the default) never wait."""

    OFF = 0
    LOW = 1
    HIGH = 2
    FULL = 3

    @classmethod
    def parse(cls, value: str | int | Autonomy) -> Autonomy:
        if isinstance(value, Autonomy):
            return value
        if isinstance(value, int) and not isinstance(value, bool):
            return cls(value)
        if isinstance(value, str) and value.upper() in cls.__members__:
            return cls[value.upper()]
        raise ValueError(f"unknown autonomy level {value!r} (known: off, low, high, full)")

    def holds(self, engine_level: Autonomy) -> bool:
        """True if a transition marked with this level must wait at ``engine_level``."""
        return self is not Autonomy.OFF and self >= engine_level


@dataclass(slots=True)
class Event:
    """A named event from an element, with a small payload. ``seq`` orders all events."""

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
    autonomy: Autonomy = Autonomy.OFF
    outward: bool = False
    where: str = ""
