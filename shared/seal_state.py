"""What one side of the link must remember about a key, kept beside the key and not in a run.

A key file (``<id>.key``: the secret and its *epoch*) gives, per epoch, one security association
per direction (:mod:`shared.seal`). Each side keeps ``<id>.<side>.state`` in the key folder (an
SQLite file in WAL mode: every change is one transaction, so a killed process leaves the old
state or the new one whole; git-ignored with the keys), one row:

* ``tx_reserved``: the highest counter this side may have sealed with. Counters are reserved
  ahead in blocks of :data:`TX_BLOCK` and the reservation is committed with a full sync (it also
  survives a power cut) before any of them is used, so a crash skips numbers but never reuses
  one: no nonce twice under one key.
* ``rx_top``/``rx_bits``: the replay window of what it received, committed before anything it
  let in is committed in the run's database (a crash in between loses those bundles; the peer
  sends them again).
* ``key_id``, ``side``, ``epoch`` and ``key`` (a fingerprint of the secret): whose state it is.

A run's database never holds any of this, so a new run (fresh ``flight.db``) under the same key
still refuses what an earlier run received. A side holds ``<id>.<side>.lock`` (an exclusive
``flock``) while it runs: one ground and one flight per key folder, never two of a side.

Epochs, on opening: state at the key's epoch: go on. State at an older epoch: a new epoch was
set up (``ground keys rotate``): start it fresh. No state, or the state of another secret: it
was lost, and what this side received under the key's epoch cannot be known, so that epoch is
refused until a new one is set up (:func:`shared.auth.rotate_key`). State newer than the key
file: an old copy of the key file; refused.
"""

from __future__ import annotations

import fcntl
import hashlib
import hmac
import os
import sqlite3
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from shared.replay import ReplayWindow

if TYPE_CHECKING:
    from shared.auth import Key

__all__ = ["SIDES", "SealSetupError", "SealState", "TX_BLOCK", "RX_WINDOW", "MAX_EPOCH", "MAX_COUNTER",
           "state_path", "state_problem", "write_fresh", "locked"]

SIDES = {"g": "ground", "f": "flight"}
TX_BLOCK = 4096
RX_WINDOW = 4096  # every copy of every bundle takes a counter: a burst after an outage reorders thousands
MAX_EPOCH = 2**32 - 1
MAX_COUNTER = 2**63 - 1  # SQLite's largest INTEGER; the header carries 8 bytes
_SCHEMA = ("CREATE TABLE state(one INTEGER PRIMARY KEY CHECK(one = 1), key_id TEXT NOT NULL, side TEXT NOT NULL, "
           "epoch INTEGER NOT NULL, key TEXT NOT NULL, tx_reserved INTEGER NOT NULL, rx_top INTEGER NOT NULL, "
           "rx_bits BLOB NOT NULL)")
_COLUMNS = ("key_id", "side", "epoch", "key", "tx_reserved", "rx_top", "rx_bits")


class SealSetupError(Exception):
    """The link cannot be sealed under this key on this side; the text says what to do."""


def state_path(directory: Path, key_id: str, side: str) -> Path:
    return Path(directory) / f"{key_id}.{side}.state"


def _lock_path(directory: Path, key_id: str, side: str) -> Path:
    return Path(directory) / f"{key_id}.{side}.lock"


def _fingerprint(key: "Key") -> str:
    return hmac.new(key.secret, b"r2-link-state-v1", hashlib.sha256).hexdigest()[:16]


def _acquire(directory: Path, key_id: str, side: str) -> int:
    path = _lock_path(directory, key_id, side)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise SealSetupError(f"{path}: key {key_id!r} is in use by another {SIDES[side]} process (pid {holder}); "
                             "one ground and one flight per key folder") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def _release(fd: int) -> None:
    os.close(fd)  # closing the descriptor drops the flock (as a killed process's does)


@contextmanager
def locked(directory: Path, key_id: str, sides: Sequence[str] = tuple(SIDES)) -> Iterator[None]:
    """Hold the locks of ``sides`` (refused while a process of one of them runs)."""
    fds: list[int] = []
    try:
        for side in sides:
            fds.append(_acquire(directory, key_id, side))
        yield
    finally:
        for fd in fds:
            _release(fd)


def _connect(path: Path) -> sqlite3.Connection:
    conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False, timeout=5.0)
    conn.execute("PRAGMA journal_mode=WAL")
    return conn


def _bits_blob(window: ReplayWindow) -> bytes:
    return window.bits.to_bytes(RX_WINDOW // 8, "big")


def write_fresh(directory: Path, key: "Key", side: str) -> None:
    """The state of a side that has used nothing of ``key``'s epoch (a new key or epoch); the
    caller holds the side's lock (:func:`locked`). Whatever was there is replaced."""
    path = state_path(directory, key.key_id, side)
    for old in (path, path.with_name(path.name + "-wal"), path.with_name(path.name + "-shm")):
        old.unlink(missing_ok=True)
    conn = _connect(path)
    try:
        conn.execute("PRAGMA synchronous=FULL")
        conn.execute("BEGIN IMMEDIATE")
        conn.execute(_SCHEMA)
        conn.execute(f"INSERT INTO state(one, {', '.join(_COLUMNS)}) VALUES(1, ?, ?, ?, ?, 0, 0, ?)",
                     (key.key_id, side, key.epoch, _fingerprint(key), bytes(RX_WINDOW // 8)))
        conn.execute("COMMIT")
    finally:
        conn.close()
    os.chmod(path, 0o600)


def _field(path: Path, row: dict[str, Any], name: str, lo: int, hi: int) -> int:
    value = row[name]
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SealSetupError(f"{path}: {name}: expected an integer in [{lo}, {hi}], got {value!r}")
    return value


def _read(path: Path, key: "Key", side: str) -> tuple[sqlite3.Connection, int, int, ReplayWindow]:
    """(connection, epoch, tx_reserved, window) of a state file, or SealSetupError naming the
    file and the field."""
    lost = (f"epoch {key.epoch} is refused (what this side received under it cannot be known); set up a new "
            f"epoch: `ground keys rotate --key-id {key.key_id} --keys {path.parent}`")
    if not path.is_file():
        raise SealSetupError(f"{path}: no link state of key {key.key_id!r} for the {SIDES[side]} (lost?): " + lost)
    conn = None
    try:
        conn = _connect(path)
        found = conn.execute(f"SELECT {', '.join(_COLUMNS)} FROM state WHERE one = 1").fetchone()
    except sqlite3.Error as exc:
        if conn is not None:
            conn.close()
        raise SealSetupError(f"{path}: file: not a link state ({exc}): " + lost) from exc
    try:
        if found is None:
            raise SealSetupError(f"{path}: state: no row: " + lost)
        row = dict(zip(_COLUMNS, found))
        if row["key_id"] != key.key_id or row["side"] != side or row["key"] != _fingerprint(key):
            raise SealSetupError(f"{path}: key: the state of another key or side than {key.key_id!r} "
                                 f"({SIDES[side]}): " + lost)
        epoch = _field(path, row, "epoch", 1, MAX_EPOCH)
        tx_reserved = _field(path, row, "tx_reserved", 0, MAX_COUNTER)
        top = _field(path, row, "rx_top", 0, MAX_COUNTER)
        bits = row["rx_bits"]
        if not isinstance(bits, bytes) or len(bits) != RX_WINDOW // 8:
            raise SealSetupError(f"{path}: rx_bits: expected {RX_WINDOW // 8} bytes, got {bits!r:.40}")
        return conn, epoch, tx_reserved, ReplayWindow(top, int.from_bytes(bits, "big"), RX_WINDOW)
    except BaseException:
        conn.close()
        raise


def state_problem(directory: str | Path, key: "Key", side: str) -> str | None:
    """Why ``side`` could not open its state of ``key`` (None if it could), without locking
    or changing anything."""
    if not 1 <= key.epoch <= MAX_EPOCH:
        return f"key {key.key_id!r} has no link epoch set up"
    try:
        conn, epoch, _, _ = _read(state_path(Path(directory), key.key_id, side), key, side)
    except SealSetupError as exc:
        return str(exc)
    conn.close()
    if epoch > key.epoch:
        return f"the {SIDES[side]}'s link state is at epoch {epoch}, the key file at {key.epoch}"
    return None


def epoch_used(directory: str | Path, key: "Key", side: str) -> bool:
    """Whether ``side`` has sent or received anything under ``key``'s epoch (a state at an older
    epoch, or none, has not)."""
    try:
        conn, epoch, tx_reserved, window = _read(state_path(Path(directory), key.key_id, side), key, side)
    except SealSetupError:
        return False
    conn.close()
    return epoch == key.epoch and (tx_reserved > 0 or window.top > 0)


class SealState:
    """One side's counters under one key and epoch, locked for this process while open."""

    def __init__(self, path: Path, key: "Key", side: str, lock_fd: int, conn: sqlite3.Connection,
                 tx_reserved: int, window: ReplayWindow) -> None:
        self.path = path
        self.key, self.side, self.epoch = key, side, key.epoch
        self._lock_fd: int | None = lock_fd
        self._conn = conn
        self._sync = ""
        self._tx_next = tx_reserved + 1
        self._tx_reserved = tx_reserved
        self.window = window
        self.fresh = tx_reserved == 0 and window.top == 0  # nothing of this epoch sent or received yet
        self._reserve()

    @classmethod
    def open(cls, directory: str | Path, key: "Key", side: str) -> "SealState":
        """Lock and load ``side``'s state of ``key`` (see the module's rules on epochs)."""
        directory = Path(directory)
        if side not in SIDES:
            raise ValueError(f"side must be one of {sorted(SIDES)}, not {side!r}")
        if not 1 <= key.epoch <= MAX_EPOCH:
            raise SealSetupError(f"key {key.key_id!r} has no link epoch set up: run "
                                 f"`ground keys rotate --key-id {key.key_id} --keys {directory}`")
        fd = _acquire(directory, key.key_id, side)
        conn = None
        try:
            path = state_path(directory, key.key_id, side)
            conn, epoch, tx_reserved, window = _read(path, key, side)
            if epoch > key.epoch:
                raise SealSetupError(f"{path}: epoch: the state is at epoch {epoch} but the key file at {key.epoch} "
                                     "(an old copy of the key file?); refused")
            if epoch < key.epoch:  # a new epoch was set up: nothing of it has been used here
                tx_reserved, window = 0, ReplayWindow(0, 0, RX_WINDOW)
            return cls(path, key, side, fd, conn, tx_reserved, window)
        except BaseException:
            if conn is not None:
                conn.close()
            _release(fd)
            raise

    def next_counter(self) -> int:
        """A counter never used before under this key and epoch (reserving a block if need be)."""
        if self._tx_next > self._tx_reserved:
            self._reserve()
        counter = self._tx_next
        self._tx_next += 1
        return counter

    def _reserve(self) -> None:
        if self._tx_next > MAX_COUNTER:
            raise SealSetupError(f"{self.path}: the counters of epoch {self.epoch} are used up: rotate the key")
        self._tx_reserved = min(MAX_COUNTER, self._tx_next + TX_BLOCK - 1)
        self._save(durable=True)

    def save(self) -> None:
        """Commit the replay window (survives a killed process)."""
        self._save(durable=False)

    def _save(self, *, durable: bool) -> None:
        if self._lock_fd is None:
            raise RuntimeError(f"{self.path}: the state was closed")
        conn = self._conn
        sync = "FULL" if durable else "NORMAL"
        if sync != self._sync:
            conn.execute(f"PRAGMA synchronous={sync}")
            self._sync = sync
        conn.execute("UPDATE state SET epoch=?, tx_reserved=?, rx_top=?, rx_bits=? WHERE one = 1",
                     (self.epoch, self._tx_reserved, self.window.top, _bits_blob(self.window)))

    def close(self) -> None:
        """Release the lock (nothing is written: what matters is already committed)."""
        if self._lock_fd is not None:
            self._conn.close()
            _release(self._lock_fd)
            self._lock_fd = None
