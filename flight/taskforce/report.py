"""Compact state reports for the downlink: one tiny message per state change, the full tree on
request. Both are :mod:`shared.protocol` messages (StateReport, TreeSnapshot) already encoded,
ready for the delivery endpoint; the ground mirrors them with :mod:`shared.tree_mirror`."""

from __future__ import annotations

from typing import Callable

from flight.taskforce.block import Block
from flight.taskforce.engine import Engine
from flight.taskforce.events import SELF
from flight.taskforce.task import Element
from shared.states import ElementState
from shared.protocol import TreeSnapshot, encode
from shared.tree_mirror import encode_change, encode_changes, snapshot_message

__all__ = ["StateReporter", "snapshot", "snapshot_of", "tree_parts"]


def tree_parts(engine: Engine) -> tuple[list[tuple[str, str, str, int]], list[tuple[str, str, str, str, int]]]:
    """(elements, edges): every element as (path, type, kind, state) in tree order, and every
    subscription as (source path, event, target path, handler, required autonomy)."""
    elements = [(el.path, el.type_name, el.kind, int(el.state)) for el in engine.root.walk()]
    edges = []
    for el in engine.root.walk():
        if isinstance(el, Block):
            def full(name: str, b: Block = el) -> str:
                return b.path if name == SELF else f"{b.path}.{name}"

            for s in el.subscriptions:
                edges.append((full(s.source), s.event, full(s.target), s.handler, int(s.autonomy)))
    return elements, edges


def snapshot_of(engine: Engine) -> TreeSnapshot:
    """The full tree as a TreeSnapshot message, for a ground that asks (or has just connected)."""
    elements, edges = tree_parts(engine)
    return snapshot_message(engine.epoch, int(engine.autonomy), engine.state_seq, elements, edges,
                            t=engine.clock.now())


def snapshot(engine: Engine) -> bytes:
    """:func:`snapshot_of`, encoded."""
    return encode(snapshot_of(engine))


class StateReporter:
    """Turns the engine's state changes into downlink messages.

    ``send(bytes)`` gets one encoded StateReport per change; with ``batch=True`` changes wait in a list
    until :meth:`flush` (the flight app flushes a batch two mission seconds after its first change)."""

    def __init__(self, engine: Engine, send: Callable[[bytes], None] | None = None, *, batch: bool = False) -> None:
        self.engine = engine
        self.send = send
        self.batch = batch
        self.outbox: list[bytes] = []
        self._pending: list[tuple[int, int, float, int]] = []
        engine.on_state_change(self._on_change)

    def _on_change(self, el: Element, state: ElementState, t: float) -> None:
        seq = self.engine.state_seq - 1  # the engine counts the change before the hooks run
        if self.batch:
            self._pending.append((el.eid, int(state), t, seq))
            return
        msg = encode_change(el.eid, state, t, self.engine.epoch, seq)
        if self.send is not None:
            self.send(msg)
        else:
            self.outbox.append(msg)

    @property
    def pending(self) -> int:
        """Changes waiting for the next :meth:`flush` (batch mode)."""
        return len(self._pending)

    def flush(self) -> bytes | None:
        """The batched changes as one message (None if there were none): each element's last
        change only. The ground mirrors states, not their history (the flight journal keeps every
        change, and failures come down as Events with their reasons), so an element that
        started and ended within one batch costs one change on the link, not three."""
        if not self._pending:
            return None
        latest: dict[int, tuple[int, int, float, int]] = {}
        for change in self._pending:
            latest.pop(change[0], None)  # re-inserted: the batch stays in the order of the last changes
            latest[change[0]] = change
        msg = encode_changes(list(latest.values()), self.engine.epoch)
        self._pending = []
        if self.send is not None:
            self.send(msg)
        return msg
