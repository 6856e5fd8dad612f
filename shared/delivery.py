"""Delay-tolerant delivery: exactly once, in order per stream, whatever the link does.

One :class:`Endpoint` per side. The sender persists every bundle before it leaves, sends each
transmission round as ``k`` copies spaced a little in time (``k`` sized from the measured loss
so that losing every copy has a ~1 % chance: on a 44-minute round trip a retransmission costs
44 minutes), and retransmits on an RTT-aware timer until the receiver's ack covers it or its
lifetime ends. An expired bundle is reported as expired locally and replaced by a *skip* that
tells the receiver to stop waiting for that sequence number; the receiver reports it as expired
too. Acks (cumulative + selective ranges, plus the receiver's measured loss of copies) are
sent with redundancy as well. A bundle below control priority (a state report, a picture) may
wait :data:`LAZY_ACK_S` for its ack, gathered into one with the others that arrive meanwhile
(every copy of an ack costs its seal, 33 B: one ack per report was most of a mission's uplink);
its sender allows for that wait before it retransmits and takes no RTT sample from it. A control
bundle, and any retransmission, is acked at once, with everything gathered so far. A bundle over
``BIG_BUNDLE_BYTES`` (a help request's snapshot) goes as one copy per round: its copies would
cost more than the retransmission they may save.

Outages are not loss (:mod:`shared.outage`): when nothing at all is heard since a round left,
the endpoint holds every round and sends small probes; when the peer is heard again it sends
one round of everything pending at once. Nothing leaves inside a planned gap of the link
profile's contact plan, and ack timers do not run through one.

Every bundle is sealed (:mod:`shared.seal`) as it leaves and opened before anything of it is
read: what fails is dropped and counted (``refused_*`` in :meth:`Endpoint.stats`), never acked,
stored or logged with a traceback, and its log lines are rate-limited. The replay window the
seal moved is on disk before the batch it let in commits. The reorder buffer is bounded per
stream (:data:`MAX_REORDER_BUNDLES`, :data:`MAX_REORDER_BYTES`): a bundle beyond it is refused
(``refused_reorder_full``), not acked, and comes again when the gap before it has filled; what
arrives while :data:`MAX_INBOUND_BYTES` wait for the service is dropped as the link would
(``refused_inbound_full``).

Everything runs on an injected :class:`shared.clock.Clock`. :meth:`Endpoint.service` does all
the work and returns when it next needs to run; a test can call it directly with a
``ManualClock``, a process runs it in :meth:`Endpoint.start`'s thread.
"""

from __future__ import annotations

import heapq
import logging
import math
import secrets
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from shared.bundle import AckBundle, DataBundle, StreamAck, MAX_RANGES, decode_bundle, encode_bundle
from shared.clock import Clock
from shared.codec import DecodeError
from shared.outage import ContactPlan, LinkWatch
from shared.ratelimit import LimitedLog
from shared.seal import LinkSeal, SealRefused, SealSetupError
from shared.store import InboxRow, OutRow, Store

__all__ = ["Endpoint", "LAZY_ACK_S", "LinkEstimate", "LossEstimator", "PRIORITY_BULK", "PRIORITY_CONTROL",
           "PRIORITY_REPORT", "copies_for", "Delivery", "DeliveryOutcome"]

log = logging.getLogger(__name__)
refusals_log = LimitedLog(log)

# Bundle priorities, one class per stream: acks, rejections, commands, help requests, final
# reports; state reports and events; tree snapshots and images
PRIORITY_BULK, PRIORITY_REPORT, PRIORITY_CONTROL = 0, 1, 2
# How long a receiver may hold the ack of a first round below control priority, gathering others
# (a transfer's reports come down every 2-15 s: held 5 s, 34 acks covered its 40 bundles)
LAZY_ACK_S = 5.0
TARGET_ALL_LOST = 0.01  # chance of losing every copy of a round we size redundancy for
MAX_COPIES = 8
BIG_BUNDLE_BYTES = 4096  # payloads larger than this go as one copy per round
DEFAULT_LIFETIME_S = 3600
_SESSION_KEY = "link.session"  # [key id, epoch] the store's sequence numbers belong to
MAX_REORDER_BUNDLES = 256  # bundles held out of order, per stream
MAX_REORDER_BYTES = 2 * 1024 * 1024  # their payload bytes, per stream
MAX_INBOUND_BYTES = 16 * 1024 * 1024  # arrived, not yet serviced (a flood must not grow memory)
Delivery = InboxRow


def _ack_hold(priority: int, tx: int) -> float:
    """How long the ack of a bundle's round ``tx`` may wait at the receiver: the first round of
    a bundle below control priority, :data:`LAZY_ACK_S`; else none (a retransmission means its
    sender is waiting)."""
    return LAZY_ACK_S if priority < PRIORITY_CONTROL and tx == 1 else 0.0


def copies_for(loss: float, target: float = TARGET_ALL_LOST) -> int:
    """Smallest k with loss**k <= target (1 on a clean link, 4 at 30 %, 7 at 50 %)."""
    if loss <= target:
        return 1
    if loss >= 0.95:
        return MAX_COPIES
    return max(1, min(MAX_COPIES, math.ceil(math.log(target) / math.log(loss) - 1e-9)))


class LossEstimator:
    """Fraction of copies lost, from (received, sent) counts, with a prior from the profile
    and a memory of ~``memory`` copies so it follows a link that changes."""

    def __init__(self, seed: float, prior: float = 20.0, memory: float = 400.0) -> None:
        self.lost = seed * prior
        self.sent = prior
        self.memory = memory

    def add(self, received: int, sent: int) -> None:
        self.lost += max(0, sent - received)
        self.sent += sent
        if self.sent > self.memory:
            scale = self.memory / self.sent
            self.lost *= scale
            self.sent *= scale

    @property
    def p(self) -> float:
        return min(1.0, max(0.0, self.lost / self.sent)) if self.sent > 0 else 0.0


@dataclass
class LinkEstimate:
    """RTT (Jacobson/Karels, Karn's rule) and loss of both directions, as one end sees them."""

    srtt: float
    rttvar: float
    rtt_seed: float
    loss_out: float  # our copies lost on the way to the peer (as the peer reports it)
    loss_in: LossEstimator
    samples: int = 0

    def add_rtt(self, sample: float) -> None:
        if self.samples == 0:
            self.srtt, self.rttvar = sample, sample / 4
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - sample)
            self.srtt = 0.875 * self.srtt + 0.125 * sample
        self.samples += 1

    @property
    def spacing(self) -> float:
        """Time between the copies of one round: short against the RTT (copies must not
        delay the ack), long enough not to fall into the same instant."""
        return min(0.25, max(0.0005, 0.004 * self.rtt_seed))

    @property
    def ack_delay(self) -> float:
        """How long a receiver gathers arrivals into one ack."""
        return min(0.25, 0.005 * self.rtt_seed)

    def rto(self, copies: int) -> float:
        margin = max(4 * self.rttvar, 0.1 * self.srtt, 0.05)
        return self.srtt + margin + (copies - 1) * self.spacing + 2 * self.ack_delay


@dataclass(frozen=True)
class DeliveryOutcome:
    """How one sent bundle ended (for the application and the benchmark)."""

    stream: int
    seq: int
    status: str  # acked | expired
    first_tx: float | None
    t: float
    rounds: int


@dataclass
class _Out:
    row: OutRow
    next_tx: float
    round_start: float | None = None
    contact_tx: int = 0  # row.tx when the current contact began (retransmission backoff restarts)


@dataclass
class _Rx:
    cum: int = 0
    buffer: dict[int, tuple[float, bool, bytes]] = field(default_factory=dict)
    buffered_bytes: int = field(default=0, init=False)  # payload bytes in ``buffer``

    def __post_init__(self) -> None:
        self.buffered_bytes = sum(len(p) for _, _, p in self.buffer.values())

    def has_room(self, size: int) -> bool:
        return len(self.buffer) < MAX_REORDER_BUNDLES and self.buffered_bytes + size <= MAX_REORDER_BYTES

    def hold(self, seq: int, created: float, expired: bool, payload: bytes) -> None:
        self.buffer[seq] = (created, expired, payload)
        self.buffered_bytes += len(payload)

    def take(self, seq: int) -> tuple[float, bool, bytes]:
        entry = self.buffer.pop(seq)
        self.buffered_bytes -= len(entry[2])
        return entry


@dataclass
class Counters:
    bundles_sent: int = 0
    rounds: int = 0
    retransmissions: int = 0
    copies_sent: int = 0
    payload_bytes: int = 0  # application bytes of each bundle, once
    overhead_bytes: int = 0  # framing of each bundle's first copy, once
    redundancy_bytes: int = 0  # extra copies of every round
    retransmission_bytes: int = 0  # first copies of rounds after the first
    ack_bundles: int = 0
    ack_bytes: int = 0  # every ack copy, sealed
    seal_overhead_bytes: int = 0  # what sealing added to every copy sent
    acked: int = 0
    expired_sent: int = 0
    probes: int = 0
    probe_bytes: int = 0
    received_copies: int = 0
    duplicates_dropped: int = 0
    delivered: int = 0
    expired_received: int = 0
    refused_malformed: int = 0  # authentic, but not a valid bundle (an integer out of range, ...)
    refused_foreign: int = 0  # authentic, but from another source than the peer
    refused_reorder_full: int = 0  # beyond the reorder buffer's bounds
    refused_inbound_full: int = 0  # arrived while MAX_INBOUND_BYTES waited for the service


class Endpoint:
    """One side of the link: a sender of its own streams and a receiver of the peer's."""

    def __init__(
        self,
        name: str,
        peer: str,
        store: Store,
        clock: Clock,
        transmit: Callable[[bytes], None],
        *,
        seal: LinkSeal,
        rtt_seed: float = 1.0,
        loss_out_seed: float = 0.0,
        loss_in_seed: float = 0.0,
        default_lifetime: int | None = None,
        on_outcome: Callable[[DeliveryOutcome], None] | None = None,
        contact_plan: ContactPlan | None = None,
        leads: bool = False,
    ) -> None:
        self.name, self.peer = name, peer
        self.store, self.clock, self._transmit = store, clock, transmit
        self.seal = seal
        self.estimate = LinkEstimate(
            srtt=rtt_seed, rttvar=rtt_seed * 0.05, rtt_seed=rtt_seed, loss_out=loss_out_seed,
            loss_in=LossEstimator(loss_in_seed),
        )
        self.default_lifetime = default_lifetime or max(DEFAULT_LIFETIME_S, int(math.ceil(20 * rtt_seed)))
        self.on_outcome = on_outcome
        self.counters = Counters()
        self.watch = LinkWatch(contact_plan, leads=leads)
        self._lock = store.lock
        self._inbound: deque[tuple[bytes, float]] = deque()  # (bytes, mission time they arrived)
        self._inbound_bytes = 0
        self._inbound_lock = threading.Lock()
        self._wake = threading.Event()
        self._inbox_ready = threading.Event()
        self._copies: list[tuple[float, int, bytes, str]] = []  # (due, tiebreak, raw, kind) heap
        self._tiebreak = 0
        self._ack_no = secrets.randbelow(2**31)
        self._ack_due: float | None = None
        self._seen_tx: dict[tuple[int, int], tuple[int, float]] = {}  # (stream, seq) -> (max tx, t)
        self._rounds_in: dict[tuple[Any, ...], tuple[int, set[int], float]] = {}
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._services = 0
        self._load()

    # ------------------------------------------------------------ set-up and threads
    def _bind_session(self) -> None:
        """One link session per epoch: a delivery store starts its sequence numbers at 1, so a
        fresh store under an epoch that already carried bundles would take an earlier session's
        bundles (a recorded pass, replayed) for its own. It needs a new epoch; a store that
        carries on (a restart after a crash) keeps its epoch."""
        here = [self.seal.key_id, self.seal.epoch]
        bound = self.store.get(_SESSION_KEY)
        if bound == here:
            return
        if bound is None and not self.seal.state.fresh:
            raise SealSetupError(
                f"link key {self.seal.key_id!r} epoch {self.seal.epoch} already carried another session's bundles "
                f"and this side's delivery store is new: set up a new epoch (`ground keys rotate --key-id "
                f"{self.seal.key_id}`) so that nothing of the earlier session is taken for this one")
        with self.store.transaction():
            self.store.put(_SESSION_KEY, here)

    def _load(self) -> None:
        self._bind_session()
        now = self.clock.now()
        with self._lock:
            self._out: dict[int, dict[int, _Out]] = {}
            for row in self.store.pending_out():
                self._out.setdefault(row.stream, {})[row.seq] = _Out(row, next_tx=now)
            cums, buffers = self.store.rx_state()
            self._rx = {s: _Rx(cum, buffers.get(s, {})) for s, cum in cums.items()}
            for s, buf in buffers.items():
                self._rx.setdefault(s, _Rx(0, buf))
            if self.store.inbox_count():
                self._inbox_ready.set()

    def start(self) -> "Endpoint":
        """Run :meth:`service` in a daemon thread until :meth:`stop`."""
        self._thread = threading.Thread(target=self._run, name=f"delivery-{self.name}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread:
            self._thread.join(timeout=5)

    def _run(self) -> None:
        while not self._stop.is_set():
            self._wake.clear()  # before servicing: a wake-up during service is not lost
            try:
                due = self.service()
            except Exception:  # keep the link alive; the fault is in the log
                log.exception("delivery service failed")
                due = None
            wait = 0.05 if due is None else self.clock.wall_timeout(max(0.0, due - self.clock.now()))
            self._wake.wait(min(wait, 0.05))

    # ------------------------------------------------------------ application side
    def send(self, payload: bytes, *, stream: int = 0, priority: int = 1, lifetime: int | None = None) -> tuple[int, int]:
        """Persist a bundle for the peer; it leaves on the next service. Inside an outer
        :meth:`Store.transaction` it is sent only if that transaction commits."""
        now = self.clock.now()
        with self.store.transaction():
            seq = self.store.next_seq(stream)
            row = OutRow(stream, seq, now, int(lifetime or self.default_lifetime), priority, payload, "pending")
            self.store.insert_out(row)
            self.store.after_commit(lambda: self._queue_out(row))
        return stream, seq

    def _queue_out(self, row: OutRow) -> None:
        self._out.setdefault(row.stream, {})[row.seq] = _Out(row, next_tx=self.clock.now())
        self.counters.bundles_sent += 1
        self._wake.set()

    def consume(self, handler: Callable[[Delivery], None], limit: int = 100) -> int:
        """Hand inbox bundles, in order, to ``handler``; each is removed from the inbox in the
        same transaction as whatever the handler writes (or sends). Returns how many."""
        done = 0
        with self._lock:
            for row in self.store.inbox_head(limit):
                with self.store.transaction():
                    handler(row)
                    self.store.inbox_done(row.id)
                done += 1
            if not self.store.inbox_count():
                self._inbox_ready.clear()
        return done

    def wait_inbox(self, wall_timeout: float) -> bool:
        """Block until the inbox has something (or ``wall_timeout`` wall seconds)."""
        return self._inbox_ready.wait(wall_timeout)

    def receive(self, raw: bytes) -> None:
        """Thread-safe entry for bytes from the link (e.g. a Zenoh callback). They are stamped
        here, on arrival: the service may run a little later (on an accelerated clock a wall
        millisecond is many mission seconds) and what arrived when must not depend on it."""
        with self._inbound_lock:
            if self._inbound_bytes + len(raw) > MAX_INBOUND_BYTES:
                self.counters.refused_inbound_full += 1  # as if the link had lost it
                return
            self._inbound_bytes += len(raw)
            self._inbound.append((bytes(raw), self.clock.now()))
        self._wake.set()

    def pending(self) -> int:
        with self._lock:
            return sum(len(s) for s in self._out.values())

    def stats(self) -> dict[str, Any]:
        with self._lock:
            out = dict(vars(self.counters))
            out.update(self.seal.stats())
            out.update(
                pending=sum(len(s) for s in self._out.values()),
                in_outage=self.watch.out, outages=self.watch.outages,
                srtt=self.estimate.srtt, rtt_samples=self.estimate.samples,
                loss_out=self.estimate.loss_out, loss_in=self.estimate.loss_in.p,
                copies_out=copies_for(self.estimate.loss_out),
            )
            return out

    # ------------------------------------------------------------ the engine
    def service(self) -> float | None:
        """Do everything that is due; return the mission time of the next thing to do."""
        with self._lock:
            now = self.clock.now()
            self._services += 1
            if self._inbound:
                with self.store.transaction():
                    while self._inbound:
                        raw, t = self._inbound.popleft()
                        with self._inbound_lock:
                            self._inbound_bytes -= len(raw)
                        self._on_raw(raw, t)
                    self.seal.persist()  # what the window let in is used before it commits
            self._expire(now)
            self._start_rounds(now)
            if self._ack_due is not None and self._ack_due <= now:
                resume = self.watch.plan.gap_end(now)
                if resume is None:
                    self._send_ack(now)
                else:  # nothing leaves inside a planned gap
                    self._ack_due = resume
            self._flush_copies(now)
            self._finalize_rounds(now)
            if self._services % 512 == 0:
                self._prune(now)
            return self._next_due(now)

    def _next_due(self, now: float) -> float | None:
        times = [self._copies[0][0]] if self._copies else []
        if self._ack_due is not None:
            times.append(self._ack_due)
        probe = self.watch.next_event(now, self.estimate.srtt, self.estimate.rto(1))
        if probe is not None:
            times.append(probe)
        for stream in self._out.values():
            for o in stream.values():
                times.append(o.next_tx)
                if o.row.status == "pending":
                    times.append(o.row.created + o.row.lifetime)
        return min(times) if times else None

    # sender
    def _expire(self, now: float) -> None:
        for stream in self._out.values():
            for o in stream.values():
                r = o.row
                if r.status == "pending" and now >= r.created + r.lifetime:
                    with self.store.transaction():
                        r.status = "skip"
                        self.store.set_status(r.stream, r.seq, "skip", now)
                        self._report(DeliveryOutcome(r.stream, r.seq, "expired", r.first_tx, now, r.tx))
                    self.counters.expired_sent += 1
                    o.next_tx = now
                    log.warning("bundle %s/%d/%d expired unacknowledged; sending a skip", self.name, r.stream, r.seq)

    def _start_rounds(self, now: float) -> None:
        due = [o for stream in self._out.values() for o in stream.values() if o.next_tx <= now]
        if self._hold(due, now):
            return
        due.sort(key=lambda o: (-o.row.priority, o.row.created))
        plan = self.watch.plan
        with self.store.transaction():
            for o in due:
                r = o.row
                payload = b"" if r.status == "skip" else r.payload
                k = 1 if len(payload) > BIG_BUNDLE_BYTES else copies_for(self.estimate.loss_out)
                r.tx += 1
                if r.first_tx is None:
                    r.first_tx = now
                o.round_start = now
                self.watch.talked(now)
                self.store.note_round(r.stream, r.seq, r.tx, r.first_tx)
                backoff = 2 ** min(r.tx - o.contact_tx - 1, 3)
                o.next_tx = plan.stretch(now, now + self.estimate.rto(k) * backoff + _ack_hold(r.priority, r.tx))
                self.counters.rounds += 1
                if r.tx > 1:
                    self.counters.retransmissions += 1
                for i in range(k):
                    raw = encode_bundle(DataBundle(
                        self.name, r.stream, r.seq, r.created, r.lifetime, r.priority, payload,
                        tx=r.tx, copy=i, copies=k, skip=r.status == "skip",
                    ))
                    if i == 0 and r.tx == 1:
                        self.counters.payload_bytes += len(payload)
                        self.counters.overhead_bytes += len(raw) - len(payload)
                    elif i == 0:
                        self.counters.retransmission_bytes += len(raw)
                    else:
                        self.counters.redundancy_bytes += len(raw)
                    self._push_copy(now + i * self.estimate.spacing, raw, "data")

    def _hold(self, due: list[_Out], now: float) -> bool:
        """Whether nothing may leave now: a planned gap (everything waits for its end) or an
        outage (everything waits for a contact). Probes go out on the watch's schedule."""
        watch, outages = self.watch, self.watch.outages
        if due and not watch.out:
            resume = watch.plan.gap_end(now)
            if resume is not None:
                for o in due:
                    o.next_tx = resume
                return True
            for o in due:  # the first whose answer is overdue with nothing heard starts an outage
                if o.round_start is not None and watch.timed_out(o.round_start, now):
                    break
        if watch.probe_due(now, self.estimate.srtt, self.estimate.rto(1)):
            self._send_probe(now)
        if watch.outages > outages:
            log.warning("%s: nothing heard from %s since an answer was due: an outage; probing", self.name, self.peer)
        if not watch.out:
            return not due
        wake = watch.next_event(now, self.estimate.srtt, self.estimate.rto(1))
        for o in due:
            o.next_tx = wake  # looked at again at each probe, sent at the contact
        return True

    def _send_probe(self, now: float) -> None:
        """An ack with no streams, one copy: the peer answers it with an ack."""
        self._ack_no += 1
        loss = int(round(self.estimate.loss_in.p * 1000))
        raw = encode_bundle(AckBundle(self.name, self._ack_no, loss, (), copy=0, copies=1))
        self.counters.probes += 1
        self._push_copy(now, raw, "probe")

    def _on_contact(self, now: float) -> None:
        """The peer is heard after an outage: everything pending goes out once, now."""
        for stream in self._out.values():
            for o in stream.values():
                o.next_tx = now
                o.contact_tx = o.row.tx
        log.info("%s: %s heard again; sending what is pending", self.name, self.peer)

    def _push_copy(self, due: float, raw: bytes, kind: str) -> None:
        self._tiebreak += 1
        heapq.heappush(self._copies, (due, self._tiebreak, raw, kind))

    def _flush_copies(self, now: float) -> None:
        while self._copies and self._copies[0][0] <= now:
            _, _, raw, kind = heapq.heappop(self._copies)
            sealed = self.seal.seal(raw)
            self.counters.copies_sent += 1
            self.counters.seal_overhead_bytes += len(sealed) - len(raw)
            if kind == "ack":
                self.counters.ack_bytes += len(sealed)
            elif kind == "probe":
                self.counters.probe_bytes += len(sealed)
            try:
                self._transmit(sealed)
            except Exception:  # the link is allowed to fail; the timers recover
                log.exception("transmit failed")

    def _on_ack(self, ack: AckBundle, now: float) -> None:
        self.estimate.loss_out = ack.loss_permille / 1000.0
        for s in ack.streams:
            stream = self._out.get(s.stream)
            if not stream:
                continue
            for seq in [q for q in stream if s.covers(q)]:
                o = stream.pop(seq)
                r = o.row
                if r.status == "pending":
                    self.store.set_status(r.stream, r.seq, "acked", now)
                    if r.tx == 1 and o.round_start is not None and not _ack_hold(r.priority, r.tx):
                        self.estimate.add_rtt(now - o.round_start)  # Karn: single-round, prompt acks only
                    self.counters.acked += 1
                    self._report(DeliveryOutcome(r.stream, r.seq, "acked", r.first_tx, now, r.tx))
                else:  # the skip of an expired bundle arrived
                    self.store.set_status(r.stream, r.seq, "expired", now)

    def _report(self, outcome: DeliveryOutcome) -> None:
        if self.on_outcome:
            self.on_outcome(outcome)

    # receiver
    def _on_raw(self, raw: bytes, now: float) -> None:
        try:
            plain = self.seal.unseal(raw)
        except SealRefused as exc:  # counted by the seal
            refusals_log.warning(exc.reason, "%s: refused %d bytes from the link (%s): %s",
                                 self.name, len(raw), exc.reason, exc.detail)
            return
        try:
            bundle = decode_bundle(plain)
        except DecodeError as exc:
            self.counters.refused_malformed += 1
            refusals_log.warning("malformed", "%s: dropped an authentic but malformed bundle (%d bytes): %s",
                                 self.name, len(plain), exc)
            return
        if bundle.source != self.peer:
            self.counters.refused_foreign += 1
            refusals_log.warning("foreign", "%s: dropped a bundle from %r (the peer is %r)",
                                 self.name, bundle.source, self.peer)
            return
        self.counters.received_copies += 1
        if self.watch.heard(now, self.estimate.srtt, data=isinstance(bundle, DataBundle)):
            self._on_contact(now)
        if isinstance(bundle, AckBundle):
            self._note_copy(("a", bundle.ack_no), bundle.copies, bundle.copy, now)
            if not bundle.streams:  # a probe: answer it
                self._schedule_ack(now)
            self._on_ack(bundle, now)
        else:
            self._on_data(bundle, now)

    def _note_copy(self, key: tuple[Any, ...], copies: int, index: int, now: float) -> None:
        entry = self._rounds_in.get(key)
        if entry is None:
            self._rounds_in[key] = (copies, {index}, now)
        else:
            entry[1].add(index)

    def _horizon(self) -> float:
        return MAX_COPIES * self.estimate.spacing + 0.1 * self.estimate.rtt_seed + 0.05

    def _finalize_rounds(self, now: float) -> None:
        horizon = self._horizon()
        for key in [k for k, (_, _, t) in self._rounds_in.items() if now - t > horizon]:
            copies, seen, _ = self._rounds_in.pop(key)
            self.estimate.loss_in.add(len(seen), copies)

    def _on_data(self, b: DataBundle, now: float) -> None:
        self._note_copy(("d", b.stream, b.seq, b.tx), b.copies, b.copy, now)
        rx = self._rx.get(b.stream)
        if rx is None:
            rx = self._rx[b.stream] = _Rx()
        known = b.seq <= rx.cum or b.seq in rx.buffer
        prev_tx, prev_t = self._seen_tx.get((b.stream, b.seq), (0, now))
        if b.tx > prev_tx:
            if (not known or prev_tx) and b.tx > prev_tx + 1 and not self.watch.in_silence(
                prev_t if prev_tx else b.created, self.estimate.srtt
            ):
                # a round in between lost every copy (counted once per gap; rounds lost in
                # an outage are not loss)
                self.estimate.loss_in.add(0, b.copies)
            self._seen_tx[(b.stream, b.seq)] = (b.tx, now)
            self._schedule_ack(now, _ack_hold(b.priority, b.tx))
        if known:
            self.counters.duplicates_dropped += 1
            return
        expired = b.skip or now > b.expires
        if b.seq == rx.cum + 1:
            self._deliver(b.stream, b.seq, b.created, expired, b.payload, now)
            rx.cum = b.seq
            while rx.cum + 1 in rx.buffer:
                seq = rx.cum + 1
                created, was_expired, payload = rx.take(seq)
                self.store.buffer_drop(b.stream, seq)
                self._deliver(b.stream, seq, created, was_expired, payload, now)
                rx.cum = seq
            self.store.set_cum(b.stream, rx.cum)
        else:
            payload = b"" if expired else b.payload
            if not rx.has_room(len(payload)):
                self.counters.refused_reorder_full += 1
                refusals_log.warning("reorder_full", "%s: refused bundle %s: %d bundles, %d bytes already held "
                                     "out of order on stream %d", self.name, b.id, len(rx.buffer),
                                     rx.buffered_bytes, b.stream)
                return
            rx.hold(b.seq, b.created, expired, payload)
            self.store.buffer_put(b.stream, b.seq, b.created, expired, payload)

    def _deliver(self, stream: int, seq: int, created: float, expired: bool, payload: bytes, now: float) -> None:
        self.store.inbox_put(stream, seq, created, now, expired, b"" if expired else payload)
        if expired:
            self.counters.expired_received += 1
            log.warning("bundle %s/%d/%d expired before delivery", self.peer, stream, seq)
        else:
            self.counters.delivered += 1
        self.store.after_commit(self._inbox_ready.set)

    def _schedule_ack(self, now: float, hold: float = 0.0) -> None:
        """An ack due after the usual gathering delay, or after ``hold`` (a lazy one): the
        earliest due of those asked for wins."""
        due = now + max(hold, self.estimate.ack_delay)
        if self._ack_due is None or due < self._ack_due:
            self._ack_due = due

    def _send_ack(self, now: float) -> None:
        self._ack_due = None
        streams = []
        for stream, rx in sorted(self._rx.items()):
            ranges: list[tuple[int, int]] = []
            for seq in sorted(rx.buffer):
                if ranges and seq == ranges[-1][1] + 1:
                    ranges[-1] = (ranges[-1][0], seq)
                elif len(ranges) < MAX_RANGES:
                    ranges.append((seq, seq))
                else:
                    break
            streams.append(StreamAck(stream, rx.cum, tuple(ranges)))
        if not streams:  # an ack names a stream (one with none is a probe)
            streams.append(StreamAck(0, 0))
        k = copies_for(self.estimate.loss_out)
        self._ack_no += 1
        loss = int(round(self.estimate.loss_in.p * 1000))
        self.counters.ack_bundles += 1
        for i in range(k):
            raw = encode_bundle(AckBundle(self.name, self._ack_no, loss, tuple(streams), copy=i, copies=k))
            self._push_copy(now + i * self.estimate.spacing, raw, "ack")

    def _prune(self, now: float) -> None:
        keep = 4 * self.estimate.rtt_seed + 600
        for key in [k for k, (_, t) in self._seen_tx.items() if now - t > keep]:
            del self._seen_tx[key]
