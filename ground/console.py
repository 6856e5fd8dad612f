"""The operator's console over a run folder: what ``ground send|watch|status`` do, as
functions, so a scripted operator (the scenario runner) plays through exactly the same code.

A :class:`Console` talks to the station only through ``ground.db``: it signs a command with the
operator's key, writes it for the station to put on the link, and reads back what the station
recorded (acknowledgements, rejections, downlinked events, link counters). The mission's
operator actions (help answers, adjust, resume, abort, pause, retry, skip, autonomy) are checked
locally first (:mod:`ground.actions`) and signed and sent exactly like commands; the block tree
is mirrored from the TreeSnapshot and StateReports that came down.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ground.actions import ActionError, adjust_params, autonomy_params, place_params
from ground.help import HelpInfo, help_requests
from ground.records import FINAL_STATUSES, PENDING_STATUSES
from shared import values
from shared.auth import DEFAULT_KEYS_DIR, Key, load_keys, sign
from shared.clock import Clock, clock_from_spec
from shared.link import store_path
from shared.link_profile import LinkProfile, load_profile
from shared.operator_vocabulary import Action
from shared.codec import DecodeError
from shared.errors import FieldError
from shared.protocol import MAX_COMMAND_BYTES, Command, OperatorAction, decode, encode
from shared.store import connect
from shared.tree_mirror import MirrorError, TreeMirror

__all__ = ["Console", "ConsoleError", "CommandStatus", "parse_args", "default_lifetime"]


class ConsoleError(Exception):
    """Something the operator must fix (no station, no key, a bad argument)."""


@dataclass(frozen=True)
class CommandStatus:
    id: str
    name: str
    status: str
    issued_at: float
    first_tx: float | None
    delivered_at: float | None
    answered_at: float | None
    code: str | None
    detail: str | None

    @property
    def final(self) -> bool:
        return self.status in FINAL_STATUSES


def parse_args(items: list[str]) -> dict[str, Any]:
    """``key=value`` words; a value is read as JSON when it parses (1, 2.5, true, [1,2]) else text."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConsoleError(f"argument {item!r} is not key=value")
        try:
            out[key] = json.loads(raw)
        except ValueError:
            out[key] = raw
    return out


def default_lifetime(profile: LinkProfile | None) -> float:
    """Long enough to cross the link a few times and survive an outage."""
    rtt = profile.rtt_s if profile else 0.0
    return max(600.0, 4 * rtt + 600.0)


def _wire_checked(message: Command | OperatorAction) -> Command | OperatorAction:
    """The board's own decoding of the message, run before it is signed: what it would refuse
    (a name with spaces, a NaN argument) is refused here, and no sequence number is spent."""
    try:
        decode(encode(message))
    except DecodeError as exc:
        raise ConsoleError(f"the board would refuse this message: {exc}") from None
    return message


def _bytes_note(value: Any) -> str:
    """How an argument of bytes (a procedure's deflated YAML) is recorded in the commands table;
    the signed payload beside it holds the bytes themselves."""
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>"
    raise TypeError(f"{type(value).__name__} is not an argument the station records")


class Console:
    def __init__(
        self,
        run_dir: str | Path,
        *,
        keys_dir: str | Path = DEFAULT_KEYS_DIR,
        key_id: str | None = None,
        sender: str = "op",
        clock: Clock | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        db = store_path(self.run_dir, "ground")
        if not db.exists():
            raise ConsoleError(f"no ground station database in {self.run_dir} (start `ground station` first)")
        self.conn = connect(db)
        self.station = self._get("station") or {}
        if not self.station:
            raise ConsoleError(f"{db} has no station record: is it a ground station database?")
        self.clock = clock or clock_from_spec(self.station.get("clock"))
        self.profile = load_profile(self.station["profile"]) if self.station.get("profile") else None
        self.keys_dir = Path(keys_dir)
        self.key_id = key_id
        self.sender = sender

    def close(self) -> None:
        self.conn.close()

    # ------------------------------------------------------------ sending
    def key(self) -> Key:
        keys = load_keys(self.keys_dir) if self.keys_dir.is_dir() else {}
        if not keys:
            raise ConsoleError(f"no operator key in {self.keys_dir}: run `ground keys generate`")
        if self.key_id:
            if self.key_id not in keys:
                raise ConsoleError(f"no key {self.key_id!r} in {self.keys_dir}; have {sorted(keys)}")
            return keys[self.key_id]
        return keys[sorted(keys)[0]]

    def send(self, name: str, args: dict[str, Any] | None = None, *, lifetime: float | None = None) -> str:
        """Sign and queue a command; returns its id (``sender.seq``)."""
        return self._submit(lambda seq, key, now, life: Command(
            name, dict(args or {}), now, life, self.sender, key.key_id, seq), lifetime)

    def act(self, action: str, target: str = "", *, request: str = "", params: dict[str, Any] | None = None,
            lifetime: float | None = None) -> str:
        """Sign and queue an operator action (a help-request answer or a control)."""
        return self._submit(lambda seq, key, now, life: OperatorAction(
            action, target, request, dict(params or {}), now, life, self.sender, key.key_id, seq), lifetime)

    # ------------------------------------------------------------ the mission's operator actions
    def adjust(self, obj: str, *, request: str = "", **offsets: float) -> str:
        """Set the template offset of ``obj`` (metres/degrees, odom axes); with ``request`` it
        also answers that help request (the robot resumes from the failed step)."""
        params = self._checked(lambda: adjust_params(obj, **offsets))
        return self._answer(Action.ADJUST, "", request, params)

    def place(self, obj: str, position: list[float], rpy_deg: list[float] | tuple[float, ...] = (0.0, 0.0, 0.0), *,
              request: str = "") -> str:
        """Put in the template of ``obj`` where the operator sees it (odom, metres/degrees) when
        perception has none; with ``request`` it also answers that help request."""
        params = self._checked(lambda: place_params(obj, position, rpy_deg))
        return self._answer(Action.PLACE, "", request, params)

    def resume(self, target: str = "", *, request: str = "") -> str:
        return self._answer(Action.RESUME, target, request)

    def abort(self, target: str = "", *, request: str = "") -> str:
        return self._answer(Action.ABORT, target, request)

    def reset(self, *, request: str = "") -> str:
        """Clear the faults after an e-stop (answering its help request, if named)."""
        return self._answer(Action.RESET, "", request)

    def pause(self, target: str = "") -> str:
        return self._answer(Action.PAUSE, target, "")

    def retry(self, target: str = "", *, request: str = "") -> str:
        return self._answer(Action.RETRY, target, request)

    def skip(self, target: str = "", *, request: str = "") -> str:
        return self._answer(Action.SKIP, target, request)

    def autonomy(self, level: str) -> str:
        return self._answer(Action.AUTONOMY, "", "", self._checked(lambda: autonomy_params(level)))

    def _checked(self, make: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        try:
            return make()
        except ActionError as exc:
            raise ConsoleError(str(exc)) from None

    def _answer(self, action: Action, target: str, request: str, params: dict[str, Any] | None = None) -> str:
        if request:
            known = {h.id: h for h in self.help_requests(pending_only=False)}
            if request not in known:
                raise ConsoleError(f"no help request {request!r} came down (have {sorted(known) or 'none'})")
            if not known[request].pending:
                done = ", ".join(f"{a['id']} {a['name']} ({a['status']})" for a in known[request].answers)
                raise ConsoleError(f"help request {request} is no longer pending"
                                   + (f": answered by {done}" if done else ": the mission has ended"))
            if action not in known[request].responses and action != Action.RESUME:  # resume answers as retry
                raise ConsoleError(f"help request {request} accepts {known[request].responses}, not {action.value!r}")
        return self.act(action.value, target, request=request, params=params)

    # ------------------------------------------------------------ what came down for the mission
    def help_requests(self, *, pending_only: bool = True) -> list[HelpInfo]:
        """Help requests (pending ones by default), snapshots saved under ``DIR/help/``."""
        found = help_requests(self.conn, self.run_dir)
        return [h for h in found if h.pending] if pending_only else found

    def tree(self) -> TreeMirror:
        """The block tree as the ground knows it: the latest TreeSnapshot, then the StateReports
        (late ones never undo newer states). When the snapshot came on the reports' own stream
        (delivered in order), only the changes after it count: earlier ones are in it, or belong
        to a Block that ran before. ``needs_snapshot`` says to ask for one."""
        mirror = TreeMirror()
        row = self.conn.execute(
            "SELECT payload, stream, seq FROM downlink WHERE type='TreeSnapshot' ORDER BY id DESC LIMIT 1").fetchone()
        if row is None:
            return mirror
        payload, stream, seq = row
        mirror.apply(payload)
        reports = self.conn.execute("SELECT payload, stream, seq FROM downlink WHERE type='StateReport' ORDER BY id")
        for data, s, q in reports:
            if s == stream and q < seq:
                continue
            try:
                mirror.apply(data)
            except MirrorError:
                continue
        return mirror

    def request_tree(self) -> str:
        """Ask the flight side for a TreeSnapshot (the ``tree`` command)."""
        return self.send("tree")

    def final_report(self) -> dict[str, Any] | None:
        rows = self.downlink(kind="FinalReport")
        return rows[-1] if rows else None

    def message(self, row_id: int) -> Any:
        """A downlinked message decoded again from the bytes that came (images included)."""
        row = self.conn.execute("SELECT payload FROM downlink WHERE id=?", (row_id,)).fetchone()
        if row is None or row[0] is None:
            raise ConsoleError(f"no downlinked message #{row_id}")
        try:
            return decode(row[0])
        except DecodeError as exc:
            raise ConsoleError(f"downlinked message #{row_id} does not decode: {exc}") from None

    def _submit(self, build: Callable[[int, Key, float, float], Any], lifetime: float | None) -> str:
        key = self.key()
        try:
            life = values.number(lifetime if lifetime is not None else default_lifetime(self.profile), "lifetime",
                                 low=0.0, open_low=True, unit="s")
        except FieldError as exc:
            raise ConsoleError(str(exc)) from None
        slot = f"{key.key_id}/{self.sender}"
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            row = self.conn.execute("SELECT next FROM auth_seq WHERE slot=?", (slot,)).fetchone()
            seq = row[0] if row else 1
            self.conn.execute("INSERT OR REPLACE INTO auth_seq(slot, next) VALUES(?, ?)", (slot, seq + 1))
            message = sign(_wire_checked(build(seq, key, self.clock.now(), life)), key)
            payload = encode(message)
            if len(payload) > MAX_COMMAND_BYTES:
                raise ConsoleError(f"command of {len(payload)} bytes exceeds {MAX_COMMAND_BYTES}")
            self._insert(message, payload)
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return message.id

    def submit_raw(self, command: Command | OperatorAction, payload: bytes | None = None) -> str:
        """Queue a message as given, unsigned or tampered (for drills and tests of the board's
        defences); ``payload`` overrides its bytes entirely."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            self._insert(command, encode(command) if payload is None else payload)
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return command.id

    def _insert(self, m: Command | OperatorAction, payload: bytes) -> None:
        kind = "command" if isinstance(m, Command) else "action"
        name = m.name if isinstance(m, Command) else m.action
        args = m.args if isinstance(m, Command) else {"target": m.target, "request": m.request, **m.params}
        try:
            self.conn.execute(
                "INSERT INTO commands(id, kind, name, args, sender, key_id, seq, issued_at, lifetime, payload, status) "
                "VALUES(?,?,?,?,?,?,?,?,?,?, 'new')",
                (m.id, kind, name, json.dumps(args, default=_bytes_note), m.sender, m.key_id, m.seq, m.issued_at, m.lifetime, payload),
            )
        except sqlite3.IntegrityError as exc:
            raise ConsoleError(f"command id {m.id} was already used") from exc

    # ------------------------------------------------------------ reading back
    def command(self, command_id: str) -> CommandStatus:
        row = self.conn.execute(
            "SELECT id, name, status, issued_at, first_tx, delivered_at, answered_at, code, detail FROM commands "
            "WHERE id=?", (command_id,)).fetchone()
        if row is None:
            raise ConsoleError(f"no command {command_id!r}")
        return CommandStatus(*row)

    def wait(self, command_id: str, *, wall_timeout: float, poll_wall_s: float = 0.01,
             on_tick: Callable[[CommandStatus], None] | None = None) -> CommandStatus:
        """Block until the command is accepted, rejected or expired (or the wall timeout)."""
        end = time.monotonic() + wall_timeout
        while True:
            status = self.command(command_id)
            if on_tick:
                on_tick(status)
            if status.final or time.monotonic() >= end:
                return status
            time.sleep(poll_wall_s)

    def downlink(self, *, after: int = 0, command_id: str | None = None, kind: str | None = None) -> list[dict[str, Any]]:
        """Downlinked messages with row id > ``after`` (each: id, type, command_id, created,
        received_at, size, body)."""
        sql = "SELECT id, type, command_id, created, received_at, stream, seq, size, body FROM downlink WHERE id > ?"
        params: list[Any] = [after]
        if command_id is not None:
            sql += " AND command_id = ?"
            params.append(command_id)
        if kind is not None:
            sql += " AND type = ?"
            params.append(kind)
        rows = self.conn.execute(sql + " ORDER BY id", params).fetchall()
        keys = ("id", "type", "command_id", "created", "received_at", "stream", "seq", "size", "body")
        return [dict(zip(keys, r[:-1] + (json.loads(r[-1]),))) for r in rows]

    def wait_event(self, command_id: str, name: str, *, wall_timeout: float, poll_wall_s: float = 0.01) -> dict | None:
        """The first downlinked Event ``name`` answering ``command_id``, waiting for it."""
        end = time.monotonic() + wall_timeout
        while time.monotonic() < end:
            for row in self.downlink(command_id=command_id, kind="Event"):
                if row["body"].get("name") == name:
                    return row
            time.sleep(poll_wall_s)
        return None

    def pending(self) -> list[CommandStatus]:
        marks = ",".join("?" * len(PENDING_STATUSES))
        rows = self.conn.execute(
            "SELECT id, name, status, issued_at, first_tx, delivered_at, answered_at, code, detail FROM commands "
            f"WHERE status IN ({marks}) ORDER BY rowid", PENDING_STATUSES).fetchall()
        return [CommandStatus(*r) for r in rows]

    def status(self) -> dict[str, Any]:
        """Link counters (as the emulator last published them), the station's delivery figures,
        pending commands and the last report."""
        last = self.conn.execute("SELECT MAX(id) FROM downlink").fetchone()[0]
        counts = dict(self.conn.execute("SELECT status, COUNT(*) FROM commands GROUP BY status").fetchall())
        return {
            "now": self.clock.now(),
            "station": self.station,
            "link": self._get("link.counters"),
            "delivery": self._get("delivery"),
            "commands": counts,
            "pending": [_as_dict(p) for p in self.pending()],
            "last_report": self.downlink(after=last - 1)[0] if last else None,
        }

    def _get(self, key: str) -> Any:
        row = self.conn.execute("SELECT value FROM kv WHERE key=?", (key,)).fetchone()
        return json.loads(row[0]) if row else None


def _as_dict(status: CommandStatus) -> dict[str, Any]:
    return {f: getattr(status, f) for f in status.__dataclass_fields__}
