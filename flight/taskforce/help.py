"""Pending help: what the engine asks the operator when a Task's own corrections ran out, kept
(and journaled) until answered. The downlink sends each one as a :class:`shared.protocol.HelpRequest`."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from shared.operator_vocabulary import DEFAULT_RESPONSES, TASK_RESPONSES

__all__ = ["PendingHelp"]


@dataclass
class PendingHelp:
    """One open question to the operator. ``element`` is the path the request is about, ``asker``
    the Task that waits for the answer, ``paused`` the element it paused meanwhile."""

    id: str
    element: str
    asker: str
    reason: str
    context: dict[str, Any] = field(default_factory=dict)  # tried, estimates, image_ref, ...
    responses: tuple[str, ...] = DEFAULT_RESPONSES  # the answers it offers (shared.operator_vocabulary)
    t: float = 0.0
    paused: str | None = None

    def __post_init__(self) -> None:
        bad = [str(r) for r in self.responses if r not in TASK_RESPONSES]
        if bad:
            raise ValueError(f"unknown help responses {bad} (known: {', '.join(TASK_RESPONSES)})")
        self.responses = tuple(str(r) for r in self.responses)  # the names, as the journal and the wire carry them

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["responses"] = list(self.responses)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PendingHelp:
        return cls(**{**d, "responses": tuple(d.get("responses", DEFAULT_RESPONSES))})
