"""One direction of the link as a deterministic discrete-event model.

``offer()`` a payload when it enters the link; ask ``due(now)`` for the payloads whose arrival
time has come (``next_due_time()`` says when to ask next). No threads, no sockets: the bridge
process drives it with a scheduler thread, and delivery tests can drive it in-process with a
``ManualClock``.

What happens to a message, in this order:

1. Bandwidth cap (if any): the message waits in a bounded transmit queue and is serialized at
   ``bandwidth_bps``; if the bytes still waiting plus its own exceed ``queue_bytes`` it is
   dropped (``queue_full``).
2. Outage: if its transmission starts inside a loss-of-signal window it is dropped (``outage``).
   The windows are placed from the channel's start, or later by ``place_outages``; the
   profile's contact plan adds its planned gaps (on the mission clock).
3. Loss model (independent or Gilbert-Elliott, stepped per message on the air): ``loss``.
4. It arrives ``delay_s + jitter`` (clamped at >= 0) after its last bit left. The link stays
   FIFO: a message never overtakes an earlier one through jitter alone...
5. ...unless it is picked for reordering (``reorder_p``): it is held back ``reorder_delay_s``
   after its FIFO place, so later messages overtake it (never earlier ones).
6. With ``duplicate_p`` a second copy arrives right after it.

Every random decision has its own stream seeded from ``rng_seed``, so the same seed and the
same offers give the same deliveries, and e.g. changing the loss does not move the jitter.
"""

from __future__ import annotations

import heapq
import itertools
import math
import random
import threading
from collections import deque
from dataclasses import asdict, dataclass
from typing import Literal

from link_emulator.jitter import sample_jitter
from link_emulator.loss import make_loss
from shared.clock import Clock
from shared.link_profile import DirectionProfile
from shared.outage import ContactPlan

Fate = Literal["accepted", "loss", "outage", "queue_full"]
DROP_CAUSES = ("loss", "outage", "queue_full")


@dataclass
class ChannelCounters:
    """Message and byte counts of one direction since the channel was made."""

    sent: int = 0
    bytes_sent: int = 0
    delivered: int = 0
    bytes_delivered: int = 0
    dropped_loss: int = 0
    bytes_dropped_loss: int = 0
    dropped_outage: int = 0
    bytes_dropped_outage: int = 0
    dropped_queue_full: int = 0
    bytes_dropped_queue_full: int = 0
    duplicated: int = 0
    reordered: int = 0

    @property
    def dropped(self) -> int:
        return self.dropped_loss + self.dropped_outage + self.dropped_queue_full

    @property
    def bytes_dropped(self) -> int:
        return self.bytes_dropped_loss + self.bytes_dropped_outage + self.bytes_dropped_queue_full


class Channel:
    """One direction of the link (see the module docstring for the model)."""

    def __init__(
        self,
        profile: DirectionProfile,
        clock: Clock,
        rng_seed: int | str,
        *,
        start: float | None = None,
        place_outages: bool = True,
        contact_plan: ContactPlan | None = None,
    ) -> None:
        self.profile = profile
        self.contact_plan = contact_plan or ContactPlan()
        self.clock = clock
        self.start = clock.now() if start is None else float(start)
        self.counters = ChannelCounters()
        streams = {
            name: random.Random(f"{rng_seed}:{name}")
            for name in ("loss", "jitter", "reorder", "duplicate")
        }
        self._rng = streams
        self._loss = make_loss(profile.loss, streams["loss"])
        self._in_flight: list[tuple[float, int, bytes]] = []  # heap of (due, seq, payload)
        self._bytes_in_flight = 0
        self._seq = itertools.count()
        self._backlog: deque[tuple[float, int]] = deque()  # (end of transmission, size)
        self._backlog_bytes = 0
        self._tx_free = -math.inf
        self._fifo_due = -math.inf
        self._last_offer = -math.inf
        self._lock = threading.Lock()
        self.outage_origin: float | None = None
        self._windows: list[tuple[float, float]] = []
        if place_outages:
            self.place_outages(self.start)

    # -- the model -------------------------------------------------------------------------

    def offer(self, payload: bytes, now: float | None = None) -> Fate:
        """A message enters the link at ``now`` (default: the clock's now). Returns its fate
        as decided at entry: ``accepted`` (it will be delivered) or the cause of its drop."""
        size = len(payload)
        with self._lock:
            t = self.clock.now() if now is None else float(now)
            t = max(t, self._last_offer)  # offers are processed in time order
            self._last_offer = t
            c = self.counters
            c.sent += 1
            c.bytes_sent += size
            tx_start, tx_end = t, t
            bandwidth = self.profile.bandwidth_bps
            if bandwidth:
                self._drain_backlog(t)
                if self._backlog_bytes + size > self.profile.queue_bytes:
                    return self._drop("queue_full", size)
                tx_start = max(t, self._tx_free)
                tx_end = tx_start + size * 8.0 / bandwidth
                self._tx_free = tx_end
                self._backlog.append((tx_end, size))
                self._backlog_bytes += size
            if self._outage_at(tx_start):
                return self._drop("outage", size)
            if self._loss.lost():
                return self._drop("loss", size)
            delay = self.profile.delay_s + sample_jitter(self.profile.jitter, self._rng["jitter"])
            arrival = tx_end + max(0.0, delay)
            due = max(arrival, self._fifo_due)
            if self._rng["reorder"].random() < self.profile.reorder_p:
                due += self.profile.reorder_delay_s  # held back: later messages overtake it
                c.reordered += 1
            else:
                self._fifo_due = due
            self._schedule(due, payload)
            if self._rng["duplicate"].random() < self.profile.duplicate_p:
                self._schedule(due, payload)
                c.duplicated += 1
            return "accepted"

    def place_outages(self, origin: float) -> None:
        """Put the profile's loss-of-signal windows at ``origin`` + their ``start_s`` (once:
        a channel made with ``place_outages=False`` has no outage until this is called)."""
        with self._lock:
            if self.outage_origin is not None:
                raise RuntimeError(f"outages already placed at {self.outage_origin}")
            self.outage_origin = float(origin)
            self._windows = [(origin + o.start_s, origin + o.end_s) for o in self.profile.outages]

    def due(self, now: float | None = None) -> list[bytes]:
        """Payloads whose arrival time is <= ``now``, in arrival order; counted as delivered."""
        out: list[bytes] = []
        with self._lock:
            t = self.clock.now() if now is None else float(now)
            while self._in_flight and self._in_flight[0][0] <= t:
                _, _, payload = heapq.heappop(self._in_flight)
                self._bytes_in_flight -= len(payload)
                self.counters.delivered += 1
                self.counters.bytes_delivered += len(payload)
                out.append(payload)
        return out

    def next_due_time(self) -> float | None:
        """Mission time of the next arrival, or None if nothing is in flight."""
        with self._lock:
            return self._in_flight[0][0] if self._in_flight else None

    def in_outage(self, now: float | None = None) -> bool:
        """Whether ``now`` is inside a loss-of-signal window."""
        return self._outage_at(self.clock.now() if now is None else now)

    def snapshot(self, now: float | None = None) -> dict[str, int | bool]:
        """Counters plus the current state (for publishing): sent, dropped by cause, queued..."""
        with self._lock:
            c = self.counters
            data: dict[str, int | bool] = asdict(c)
            data["dropped"] = c.dropped
            data["bytes_dropped"] = c.bytes_dropped
            data["queued"] = len(self._in_flight)
            data["bytes_queued"] = self._bytes_in_flight
        data["in_outage"] = self.in_outage(now)
        return data

    # -- internals -------------------------------------------------------------------------

    def _schedule(self, due: float, payload: bytes) -> None:
        heapq.heappush(self._in_flight, (due, next(self._seq), payload))
        self._bytes_in_flight += len(payload)

    def _drain_backlog(self, t: float) -> None:
        while self._backlog and self._backlog[0][0] <= t:
            self._backlog_bytes -= self._backlog.popleft()[1]

    def _outage_at(self, t: float) -> bool:
        return any(start <= t < end for start, end in self._windows) or self.contact_plan.gap_end(t) is not None

    def _drop(self, cause: str, size: int) -> Fate:
        setattr(self.counters, f"dropped_{cause}", getattr(self.counters, f"dropped_{cause}") + 1)
        name = f"bytes_dropped_{cause}"
        setattr(self.counters, name, getattr(self.counters, name) + size)
        return cause  # type: ignore[return-value]
