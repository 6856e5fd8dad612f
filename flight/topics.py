"""The flight side's in-process publish/subscribe bus (docs/contracts.md, "Flight-side topics").

Pieces of the flight software (camera feed, marker detector, Transform Supervisor, AT
Supervisor, planning scene) talk only through named topics, never by calling each other: each
piece knows its own inputs and outputs and nothing of its neighbours, so any one of them can be
replaced. Delivery is synchronous: ``publish`` returns after every subscriber has run.

A subscription pattern is a topic name, or a name whose last segment is ``*``
(``scene/*``, ``object_pose/*``), which matches every topic one level below that prefix.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["TopicBus", "Subscription"]

_log = logging.getLogger(__name__)

Callback = Callable[[Any], None]


@dataclass(frozen=True)
class Subscription:
    """A handle returned by :meth:`TopicBus.subscribe`, to cancel it later."""

    pattern: str
    callback: Callback
    serial: int


def _check_pattern(pattern: str) -> None:
    parts = pattern.split("/")
    if not pattern or any(p == "" for p in parts):
        raise ValueError(f"bad topic pattern {pattern!r}: empty segment")
    if any("*" in p for p in parts[:-1]) or (parts[-1] != "*" and "*" in parts[-1]):
        raise ValueError(f"bad topic pattern {pattern!r}: '*' is allowed only as the whole last segment")


def _matches(pattern: str, topic: str) -> bool:
    if not pattern.endswith("/*"):
        return pattern == topic
    prefix = pattern[:-1]  # keeps the trailing '/'
    rest = topic[len(prefix):]
    return topic.startswith(prefix) and rest != "" and "/" not in rest


class TopicBus:
    """Synchronous topic bus. Callbacks receive the message only (messages say what they are).

    A subscriber that raises does not stop delivery to the others: its exception is logged
    and counted in :attr:`errors`, so one broken piece cannot silence the chain.
    """

    def __init__(self) -> None:
        self._subs: list[Subscription] = []
        self._lock = threading.Lock()
        self._serial = 0
        self.errors = 0

    def subscribe(self, pattern: str, callback: Callback) -> Subscription:
        _check_pattern(pattern)
        with self._lock:
            self._serial += 1
            sub = Subscription(pattern, callback, self._serial)
            self._subs.append(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            self._subs = [s for s in self._subs if s.serial != sub.serial]

    def publish(self, topic: str, message: Any) -> int:
        """Deliver ``message`` to every matching subscriber; returns how many received it."""
        _check_pattern(topic)
        if topic.endswith("*"):
            raise ValueError(f"cannot publish on a pattern: {topic!r}")
        with self._lock:
            targets = [s for s in self._subs if _matches(s.pattern, topic)]
        for sub in targets:
            try:
                sub.callback(message)
            except Exception:  # noqa: BLE001 - one bad subscriber must not stop the others
                self.errors += 1
                _log.exception("subscriber of %r (pattern %r) failed", topic, sub.pattern)
        return len(targets)
