"""Help requests: what the robot asks the operator when its own corrections ran out."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["HelpRequest", "RESPONSES", "DEFAULT_RESPONSES"]

# retry: try the failed step again; skip: go on as if it succeeded; adjust: apply the
# operator's corrections (e.g. a template offset, in ``data``) and resume; place: the operator
# put in a template perception could not (``data`` names the object), try again; abort: end the block.
RESPONSES = ("retry", "skip", "adjust", "place", "abort")
DEFAULT_RESPONSES = ("retry", "skip", "adjust", "abort")  # what a request offers unless its asker says


@dataclass
class HelpRequest:
    """One question to the operator. ``element`` is the path the request is about, ``asker``
    the Task that waits for the answer, ``paused`` the element it paused meanwhile."""

    id: str
    element: str
    asker: str
    reason: str
    context: dict[str, Any] = field(default_factory=dict)  # tried, estimates, image_ref, ...
    responses: tuple[str, ...] = DEFAULT_RESPONSES
    t: float = 0.0
    paused: str | None = None

    def __post_init__(self) -> None:
        bad = [r for r in self.responses if r not in RESPONSES]
        if bad:
            raise ValueError(f"unknown help responses {bad} (known: {', '.join(RESPONSES)})")
        self.responses = tuple(self.responses)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["responses"] = list(self.responses)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> HelpRequest:
        return cls(**{**d, "responses": tuple(d.get("responses", DEFAULT_RESPONSES))})
