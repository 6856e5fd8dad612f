"""The ground station: the long-lived ground process.

It owns the ground end of the link (Zenoh session, delivery endpoint, ``ground.db``, the link's
seal), moves commands the CLI wrote into the database onto the link, writes everything that comes
down into the database (each bundle opened by the seal first: what is not authentic and fresh is
refused, counted and never stored or shown), and keeps the link emulator's latest counters and its own delivery figures there
for ``ground status``. Messages and their effects on the tables commit together with the
delivery state, so a SIGKILL loses or duplicates nothing. It also writes the ground's rerun
recording (``ground.rrd``, :mod:`ground.recording`) as things go up and come down.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from ground.recording import GroundRecorder
from ground.records import command_of, create_tables, to_jsonable
from shared import keys as kx
from shared.clock import Clock
from shared.codec import DecodeError, Limits, unpack
from shared.delivery import PRIORITY_CONTROL, Delivery, DeliveryOutcome
from shared.link import LinkEnd, open_link_end, store_path
from shared.link_profile import LinkProfile
from shared.protocol import Ack, Message, Rejection, decode
from shared.ratelimit import LimitedLog
from shared.seal import LinkSeal
from shared.store import Store

__all__ = ["Station", "COMMAND_STREAM", "record_downlink"]

log = logging.getLogger("ground.station")
refusals_log = LimitedLog(log)

COMMAND_STREAM = 0
_STATS_PERIOD_WALL_S = 0.5
_POLL_WALL_S = 0.002  # how often new CLI commands are picked up (bounds the queueing delay)
_COUNTER_LIMITS = Limits(max_bytes=64 * 1024, max_map=64, max_depth=4)


class Station:
    def __init__(
        self,
        session: zenoh.Session,
        run_dir: Path,
        clock: Clock,
        seal: LinkSeal,
        *,
        clock_spec: str,
        profile: LinkProfile | None,
        run_id: str | None = None,
        record: bool = True,
        transport: dict[str, Any] | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.run_id = run_id or self.run_dir.resolve().name
        self.clock = clock
        self.store = Store(store_path(self.run_dir, "ground"))
        with self.store.transaction() as conn:
            create_tables(conn)
            self.store.put("station", {
                "pid": os.getpid(), "clock": clock_spec, "profile": profile.source if profile else None,
                "profile_name": profile.name if profile else None, "started": clock.now(), "run_id": self.run_id,
            })
            self.store.put("transport", transport)  # what the ground network's session was opened with
        self.recorder = GroundRecorder(self.run_dir, self.run_id) if record else None
        self._counters: queue.SimpleQueue[bytes] = queue.SimpleQueue()
        self.end: LinkEnd = open_link_end(
            session, name="g", peer="f", out_key=kx.UPLINK, in_key=kx.DOWNLINK, store=self.store, seal=seal,
            clock=clock, profile=profile, outbound="up", on_outcome=self._on_outcome,
        )
        self.end.keep.append(session.declare_subscriber(kx.LINK_COUNTERS, lambda s: self._counters.put(s.payload.to_bytes())))
        self._last_stats = 0.0

    # ------------------------------------------------------------ the loop
    def run(self, stop: threading.Event) -> None:
        try:
            while not stop.is_set():
                self.step()
                self.end.endpoint.wait_inbox(_POLL_WALL_S)
        finally:
            self.write_stats()
            self.end.close()
            if self.recorder is not None:
                self.recorder.close()

    def step(self) -> None:
        self._queue_new_commands()
        self.end.endpoint.consume(self._on_downlink)
        self._take_counters()
        if time.monotonic() - self._last_stats > _STATS_PERIOD_WALL_S:
            self.write_stats()

    def write_stats(self) -> None:
        self._last_stats = time.monotonic()
        with self.store.transaction():
            self.store.put("delivery", {"t": self.clock.now(), "link_present": self.end.peer_present(),
                                        **self.end.endpoint.stats()})

    # ------------------------------------------------------------ uplink
    def _queue_new_commands(self) -> None:
        rows = self.store.conn.execute(
            "SELECT id, kind, name, args, payload FROM commands WHERE status='new' ORDER BY rowid").fetchall()
        for cid, kind, name, args, payload in rows:
            now = self.clock.now()
            with self.store.transaction() as conn:
                _, seq = self.end.endpoint.send(payload, stream=COMMAND_STREAM, priority=PRIORITY_CONTROL)
                conn.execute("UPDATE commands SET status='queued', bundle_seq=?, queued_at=? WHERE id=?",
                             (seq, now, cid))
            log.info("%s %s %s queued as bundle %d", kind, cid, name, seq)
            if self.recorder is not None:
                self.recorder.sent(now, kind, name, cid, json.loads(args), len(payload))

    def _on_outcome(self, outcome: DeliveryOutcome) -> None:
        """Called by the endpoint inside its transaction when one of our bundles ends."""
        if outcome.stream != COMMAND_STREAM:
            return
        conn = self.store.conn
        if outcome.status == "acked":
            conn.execute("UPDATE commands SET first_tx=?, delivered_at=? WHERE bundle_seq=?",
                         (outcome.first_tx, outcome.t, outcome.seq))
            conn.execute("UPDATE commands SET status='delivered' WHERE bundle_seq=? AND status='queued'", (outcome.seq,))
        else:
            conn.execute("UPDATE commands SET first_tx=?, status='expired', answered_at=?, code='expired', "
                         "detail='the bundle expired before it was acknowledged' WHERE bundle_seq=? AND status IN "
                         "('queued', 'delivered')", (outcome.first_tx, outcome.t, outcome.seq))
            log.warning("command bundle %d expired", outcome.seq)

    # ------------------------------------------------------------ downlink
    def _on_downlink(self, d: Delivery) -> None:
        message, kind = record_downlink(self.store.conn, d)
        if self.recorder is not None and not d.expired:
            self.recorder.received(d.received_at, message, created=d.created, size=len(d.payload), kind=kind)

    def _take_counters(self) -> None:
        latest: dict[str, Any] | None = None
        while True:
            try:
                raw = self._counters.get_nowait()
            except queue.Empty:
                break
            try:
                value = unpack(raw, _COUNTER_LIMITS)
            except DecodeError as exc:
                refusals_log.warning("counters", "bad link counters: %s", exc)
                continue
            if isinstance(value, dict):
                latest = value
        if latest is not None:
            latest["received_at"] = self.clock.now()
            with self.store.transaction():
                self.store.put("link.counters", latest)
            if self.recorder is not None:
                self.recorder.counters(latest["received_at"], latest)


def record_downlink(conn, d: Delivery) -> tuple[Message | None, str]:  # noqa: ANN001 - sqlite3.Connection
    """Write one delivered downlink message into the ground's tables (inside the caller's
    transaction) and apply what it answers; returns the message (None if it did not decode)
    and its type name."""
    if d.expired:
        conn.execute("INSERT INTO downlink(type, command_id, created, received_at, stream, seq, size, body) "
                     "VALUES('expired', NULL, ?, ?, ?, ?, 0, '{}')", (d.created, d.received_at, d.stream, d.seq))
        return None, "expired"
    try:
        message = decode(d.payload)
        kind, body, cid = type(message).__name__, to_jsonable(message), command_of(message)
    except DecodeError as exc:
        message, kind, body, cid = None, "malformed", {"error": str(exc)}, None
    conn.execute(
        "INSERT INTO downlink(type, command_id, created, received_at, stream, seq, size, body, payload) "
        "VALUES(?,?,?,?,?,?,?,?,?)",
        (kind, cid, d.created, d.received_at, d.stream, d.seq, len(d.payload), json.dumps(body), d.payload),
    )
    if cid:
        conn.execute("UPDATE commands SET first_tx=(SELECT first_tx FROM outbox WHERE stream=? AND "
                     "seq=commands.bundle_seq) WHERE id=? AND first_tx IS NULL", (COMMAND_STREAM, cid))
    if isinstance(message, Ack):
        conn.execute("UPDATE commands SET status='accepted', answered_at=? WHERE id=? AND status IN "
                     "('new', 'queued', 'delivered')", (d.received_at, message.command_id))
    elif isinstance(message, Rejection) and message.code != "replay":
        # a refused replay names the genuine command's id but is about a copy of it
        conn.execute("UPDATE commands SET status='rejected', answered_at=?, code=?, detail=? WHERE id=? AND "
                     "status IN ('new', 'queued', 'delivered')",
                     (d.received_at, message.code, message.detail, message.command_id))
    return message, kind
