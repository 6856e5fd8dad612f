"""Element states of TaskForce, and the 32-bit element ids that let the ground mirror a
running Block from tiny state-change reports (as FlexBE does with a hash per transition)."""

from __future__ import annotations

import hashlib
from enum import IntEnum


class ElementState(IntEnum):
    IDLE = 0
    RUNNING = 1
    SUCCEEDED = 2
    FAILED = 3
    PAUSED = 4
    WAITING_OPERATOR = 5
    ABORTED = 6
    SKIPPED = 7

    @property
    def final(self) -> bool:
        return self in (ElementState.SUCCEEDED, ElementState.FAILED, ElementState.ABORTED, ElementState.SKIPPED)


def element_id(path: str) -> int:
    """Stable 32-bit id of an element from its dotted path in the tree (e.g. ``remove_ctb.press``)."""
    return int.from_bytes(hashlib.blake2s(path.encode("utf-8"), digest_size=4).digest(), "big")
