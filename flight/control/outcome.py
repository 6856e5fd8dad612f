"""Outcomes: how every plan and every execution ends, in the words the watchers count.

The reasons are fixed by docs/contracts.md. A Plan_Watcher counts plan outcomes (replan on
``no_ik``/``no_plan``/``collision``, give up after five), an Execute_Watcher counts execution
outcomes (retry on ``tracking_error``/``unexpected_force``/``timeout``, stop on ``fault``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

__all__ = ["Reason", "Outcome", "OutcomeKind"]

OutcomeKind = Literal["plan", "execute"]


class Reason(str, Enum):
    """The outcome reasons of docs/contracts.md (values are the wire names)."""

    SUCCESS = "success"
    NO_IK = "no_ik"
    NO_PLAN = "no_plan"
    COLLISION = "collision"
    TRACKING_ERROR = "tracking_error"
    UNEXPECTED_FORCE = "unexpected_force"
    FAULT = "fault"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class Outcome:
    """The end of one plan or one execution.

    ``waypoint`` names the waypoint where it ended (the failing one on failure); ``detail`` is a
    human-readable sentence for the operator; ``figures`` carries measured numbers (errors,
    forces, times) for reports.
    """

    kind: OutcomeKind
    reason: Reason
    detail: str = ""
    object: str | None = None
    waypoint_set: str | None = None
    waypoint: str | None = None
    stamp: float = 0.0
    figures: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.reason is Reason.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain data for events, journals and downlink reports."""
        return {
            "kind": self.kind,
            "reason": self.reason.value,
            "detail": self.detail,
            "object": self.object,
            "waypoint_set": self.waypoint_set,
            "waypoint": self.waypoint,
            "stamp": self.stamp,
            "figures": dict(self.figures),
        }
