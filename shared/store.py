"""SQLite (WAL) persistence of one delivery endpoint, in the run folder.

What a SIGKILL must not lose lives here: the outbox (every bundle not yet acknowledged, with
its sequence number), the receiver's cumulative position and out-of-order buffer per stream,
and the inbox of bundles delivered in order but not yet taken by the application. The
application keeps its own tables in the same file and changes them inside the same
:meth:`Store.transaction` as the delivery state, so "taken from the inbox" and "its effects"
commit together: exactly once across a crash.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["Store", "OutRow", "InboxRow"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS tx_seq(stream INTEGER PRIMARY KEY, next INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS outbox(
    stream INTEGER NOT NULL, seq INTEGER NOT NULL, created REAL NOT NULL, lifetime INTEGER NOT NULL,
    priority INTEGER NOT NULL, payload BLOB, status TEXT NOT NULL, tx INTEGER NOT NULL DEFAULT 0,
    first_tx REAL, acked_at REAL, expired_at REAL, PRIMARY KEY(stream, seq));
CREATE INDEX IF NOT EXISTS outbox_status ON outbox(status);
CREATE TABLE IF NOT EXISTS rx_cum(stream INTEGER PRIMARY KEY, cum INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS rx_buffer(
    stream INTEGER NOT NULL, seq INTEGER NOT NULL, created REAL NOT NULL, skip INTEGER NOT NULL,
    payload BLOB NOT NULL, PRIMARY KEY(stream, seq));
CREATE TABLE IF NOT EXISTS inbox(
    id INTEGER PRIMARY KEY AUTOINCREMENT, stream INTEGER NOT NULL, seq INTEGER NOT NULL,
    created REAL NOT NULL, received_at REAL NOT NULL, expired INTEGER NOT NULL, payload BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS kv(key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""


@dataclass
class OutRow:
    stream: int
    seq: int
    created: float
    lifetime: int
    priority: int
    payload: bytes
    status: str  # pending | skip (expired, skip not yet acked) | acked | expired
    tx: int = 0
    first_tx: float | None = None


@dataclass(frozen=True)
class InboxRow:
    id: int
    stream: int
    seq: int
    created: float
    received_at: float
    expired: bool
    payload: bytes


def connect(path: str | Path, timeout: float = 10.0) -> sqlite3.Connection:
    """A connection in autocommit mode (we issue BEGIN ourselves), WAL, NORMAL sync.

    NORMAL is durable against a killed process (the OS has the pages), which is what the
    link requires; only a power cut could drop the last commits."""
    conn = sqlite3.connect(str(path), timeout=timeout, isolation_level=None, check_same_thread=False)
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=NORMAL")
    conn.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
    return conn


class Store:
    """One endpoint's database. All access goes through :attr:`lock` (a re-entrant lock)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.conn = connect(self.path)
        self.lock = threading.RLock()
        self._depth = 0
        self._failed = False
        self._after: list[Callable[[], None]] = []
        with self.transaction() as c:
            for statement in filter(str.strip, _SCHEMA.split(";")):
                c.execute(statement)

    def close(self) -> None:
        with self.lock:
            self.conn.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """BEGIN IMMEDIATE ... COMMIT; nested calls join the outer transaction, and an
        exception anywhere inside rolls the whole of it back."""
        with self.lock:
            outer = self._depth == 0
            if outer:
                self.conn.execute("BEGIN IMMEDIATE")
                self._failed = False
            self._depth += 1
            try:
                yield self.conn
            except BaseException:
                self._failed = True
                raise
            finally:
                self._depth -= 1
                if outer:
                    hooks, self._after = self._after, []
                    if self._failed:
                        self.conn.execute("ROLLBACK")
                    else:
                        self.conn.execute("COMMIT")
                        for hook in hooks:
                            hook()

    def after_commit(self, hook: Callable[[], None]) -> None:
        """Run ``hook`` once the current transaction commits (dropped on rollback)."""
        if self._depth == 0:
            hook()
        else:
            self._after.append(hook)

    # ------------------------------------------------------------ sender side
    def next_seq(self, stream: int) -> int:
        row = self.conn.execute("SELECT next FROM tx_seq WHERE stream=?", (stream,)).fetchone()
        seq = row[0] if row else 1
        self.conn.execute("INSERT OR REPLACE INTO tx_seq(stream, next) VALUES(?, ?)", (stream, seq + 1))
        return seq

    def insert_out(self, row: OutRow) -> None:
        self.conn.execute(
            "INSERT INTO outbox(stream, seq, created, lifetime, priority, payload, status, tx) VALUES(?,?,?,?,?,?,?,0)",
            (row.stream, row.seq, row.created, row.lifetime, row.priority, row.payload, row.status),
        )

    def note_round(self, stream: int, seq: int, tx: int, first_tx: float | None) -> None:
        self.conn.execute("UPDATE outbox SET tx=?, first_tx=? WHERE stream=? AND seq=?", (tx, first_tx, stream, seq))

    def set_status(self, stream: int, seq: int, status: str, t: float) -> None:
        column = {"acked": "acked_at", "skip": "expired_at", "expired": "expired_at"}[status]
        keep_payload = "" if status == "skip" else ", payload=NULL"
        self.conn.execute(
            f"UPDATE outbox SET status=?, {column}=COALESCE({column}, ?){keep_payload} WHERE stream=? AND seq=?",
            (status, t, stream, seq),
        )

    def pending_out(self) -> list[OutRow]:
        rows = self.conn.execute(
            "SELECT stream, seq, created, lifetime, priority, COALESCE(payload, x''), status, tx, first_tx "
            "FROM outbox WHERE status IN ('pending', 'skip') ORDER BY stream, seq"
        ).fetchall()
        return [OutRow(*r) for r in rows]

    # ------------------------------------------------------------ receiver side
    def rx_state(self) -> tuple[dict[int, int], dict[int, dict[int, tuple[float, bool, bytes]]]]:
        cums = dict(self.conn.execute("SELECT stream, cum FROM rx_cum").fetchall())
        buffers: dict[int, dict[int, tuple[float, bool, bytes]]] = {}
        for stream, seq, created, skip, payload in self.conn.execute(
            "SELECT stream, seq, created, skip, payload FROM rx_buffer"
        ):
            buffers.setdefault(stream, {})[seq] = (created, bool(skip), payload)
        return cums, buffers

    def set_cum(self, stream: int, cum: int) -> None:
        self.conn.execute("INSERT OR REPLACE INTO rx_cum(stream, cum) VALUES(?, ?)", (stream, cum))

    def buffer_put(self, stream: int, seq: int, created: float, skip: bool, payload: bytes) -> None:
        self.conn.execute(
            "INSERT OR REPLACE INTO rx_buffer(stream, seq, created, skip, payload) VALUES(?,?,?,?,?)",
            (stream, seq, created, int(skip), payload),
        )

    def buffer_drop(self, stream: int, seq: int) -> None:
        self.conn.execute("DELETE FROM rx_buffer WHERE stream=? AND seq=?", (stream, seq))

    def inbox_put(self, stream: int, seq: int, created: float, received_at: float, expired: bool, payload: bytes) -> None:
        self.conn.execute(
            "INSERT INTO inbox(stream, seq, created, received_at, expired, payload) VALUES(?,?,?,?,?,?)",
            (stream, seq, created, received_at, int(expired), payload),
        )

    def inbox_head(self, limit: int) -> list[InboxRow]:
        rows = self.conn.execute(
            "SELECT id, stream, seq, created, received_at, expired, payload FROM inbox ORDER BY id LIMIT ?", (limit,)
        ).fetchall()
        return [InboxRow(r[0], r[1], r[2], r[3], r[4], bool(r[5]), r[6]) for r in rows]

    def inbox_count(self) -> int:
        return self.conn.execute("SELECT COUNT(*) FROM inbox").fetchone()[0]

    def inbox_done(self, row_id: int) -> None:
        self.conn.execute("DELETE FROM inbox WHERE id=?", (row_id,))

    # ------------------------------------------------------------ application state
    def get(self, key: str, default: Any = None) -> Any:
        row = self.conn.execute("SELECT value FROM kv WHERE key=?", (key,)).fetchone()
        return json.loads(row[0]) if row else default

    def put(self, key: str, value: Any) -> None:
        self.conn.execute("INSERT OR REPLACE INTO kv(key, value) VALUES(?, ?)", (key, json.dumps(value)))
