"""Memory an engine owns for the Tasks of its run: what one step learned that a later step uses.

TaskForce knows nothing of what is remembered (poses, plans: the library's types). A library
subclasses :class:`JournaledMemory` with typed methods; each change it makes goes through
:meth:`JournaledMemory.changed` as one JSON-able record, which the owning engine journals
(``k: "smem"``), and :meth:`JournaledMemory.apply` rebuilds the contents from those records
when a restarted flight process restores the engine from its journal.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["JournaledMemory"]

Change = dict[str, Any]


class JournaledMemory:
    """Base of an engine's step memory: every change is one record, replayable in order."""

    def __init__(self) -> None:
        self._sink: Callable[[Change], None] | None = None

    def bind(self, sink: Callable[[Change], None]) -> None:
        """The engine that now owns this memory journals its changes through ``sink``."""
        self._sink = sink

    def changed(self, change: Change) -> None:
        """Apply ``change`` and hand it to the owning engine's journal."""
        self.apply(change)
        if self._sink is not None:
            self._sink(change)

    def apply(self, change: Change) -> None:
        """Apply one change record (a live change, or one read back from the journal)."""
        raise NotImplementedError

    def snapshot(self) -> Iterable[Change]:
        """Records that rebuild the present contents: a memory carried into a new engine (the
        next teleoperated step) is written at the head of that engine's journal."""
        raise NotImplementedError
