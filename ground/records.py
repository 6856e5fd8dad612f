"""The ground's own tables in ``ground.db`` (beside the delivery's), shared by the station
process and the short CLI commands that talk to it through the database.

* ``commands``: every command/action the operator sent, its payload, and how it fared:
  ``new`` (written by the CLI) -> ``queued`` (in the delivery outbox) -> ``delivered`` (the
  bundle was acknowledged) -> ``accepted`` | ``rejected`` (the flight's answer), or ``expired``.
  The first answer is final, and a Rejection with code ``replay`` (the flight refused a copy of
  the command, and names the genuine one's id) changes nothing: it is only recorded.
* ``downlink``: every message that came down, decoded (``body``, JSON) and as it came
  (``payload``: the message bytes, so images and tree reports can be read back exactly), with
  its bundle's creation time.
* ``auth_seq``: the next sequence number per (key, sender), so they stay monotonic across CLIs.
"""

from __future__ import annotations

import base64
import dataclasses
import enum
from typing import Any

from shared.protocol import Message

SCHEMA = """
CREATE TABLE IF NOT EXISTS commands(
    id TEXT PRIMARY KEY, kind TEXT NOT NULL, name TEXT NOT NULL, args TEXT NOT NULL,
    sender TEXT NOT NULL, key_id TEXT NOT NULL, seq INTEGER NOT NULL, issued_at REAL NOT NULL,
    lifetime REAL NOT NULL, payload BLOB NOT NULL, status TEXT NOT NULL, bundle_seq INTEGER,
    queued_at REAL, first_tx REAL, delivered_at REAL, answered_at REAL, code TEXT, detail TEXT);
CREATE INDEX IF NOT EXISTS commands_status ON commands(status);
CREATE TABLE IF NOT EXISTS downlink(
    id INTEGER PRIMARY KEY AUTOINCREMENT, type TEXT NOT NULL, command_id TEXT, created REAL NOT NULL,
    received_at REAL NOT NULL, stream INTEGER NOT NULL, seq INTEGER NOT NULL, size INTEGER NOT NULL,
    body TEXT NOT NULL, payload BLOB);
CREATE INDEX IF NOT EXISTS downlink_command ON downlink(command_id);
CREATE INDEX IF NOT EXISTS downlink_type ON downlink(type);
CREATE TABLE IF NOT EXISTS auth_seq(slot TEXT PRIMARY KEY, next INTEGER NOT NULL);
"""

FINAL_STATUSES = ("accepted", "rejected", "expired")
PENDING_STATUSES = ("new", "queued", "delivered")


def create_tables(conn) -> None:  # noqa: ANN001 - sqlite3.Connection
    for statement in filter(str.strip, SCHEMA.split(";")):
        conn.execute(statement)


def to_jsonable(value: Any) -> Any:
    """A message as plain JSON (bytes as base64 with their length, enums by name)."""
    if isinstance(value, Message) or dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"type": type(value).__name__, **out} if isinstance(value, Message) else out
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, bytes):
        return {"bytes": len(value), "b64": base64.b64encode(value).decode() if len(value) <= 64 else None}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    return value


def command_of(message: Message) -> str | None:
    """The command id a downlink message answers, if any."""
    cid = getattr(message, "command_id", None)
    if cid:
        return cid
    data = getattr(message, "data", None)
    if isinstance(data, dict) and isinstance(data.get("command"), str):
        return data["command"]
    return None
