"""Help requests as the ground sees them: what came down, what the robot tried and used, the
snapshot image as a file, and whether the operator has answered.

A request is *pending* until an operator action names it (and was not rejected or expired on
the way), or until a final report came down after it (the mission ended without the answer)."""

from __future__ import annotations

import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shared.codec import DecodeError
from shared.protocol import HelpRequest, decode

__all__ = ["HelpInfo", "help_requests", "snapshot_path"]

_DEAD = ("rejected", "expired")


@dataclass
class HelpInfo:
    id: str
    element: str
    reason: str
    context: dict[str, Any]
    responses: list[str]
    t: float  # when the robot asked (board time)
    received_at: float  # when it reached the ground
    row: int  # downlink row id
    jpeg_path: Path | None = None
    answers: list[dict[str, Any]] = field(default_factory=list)  # actions naming it: id, name, status, code
    closed_by_final: bool = False

    @property
    def pending(self) -> bool:
        return not self.closed_by_final and not any(a["status"] not in _DEAD for a in self.answers)

    @property
    def estimates(self) -> dict[str, Any]:
        est = self.context.get("estimates")
        return est if isinstance(est, dict) else {}

    @property
    def tried(self) -> list[Any]:
        tried = self.context.get("tried")
        return list(tried) if isinstance(tried, (list, tuple)) else ([] if tried is None else [tried])


def snapshot_path(run_dir: Path, request_id: str) -> Path:
    return Path(run_dir) / "help" / f"{request_id}.jpg"


def help_requests(conn: sqlite3.Connection, run_dir: Path) -> list[HelpInfo]:
    """Every help request that came down, oldest first, with its snapshot written to
    ``DIR/help/<id>.jpg`` (once) and the operator actions that answer it."""
    final_rows = [r[0] for r in conn.execute("SELECT id FROM downlink WHERE type='FinalReport' ORDER BY id")]
    answers: dict[str, list[dict[str, Any]]] = {}
    for cid, name, args, status, code in conn.execute(
            "SELECT id, name, json_extract(args, '$.request'), status, code FROM commands WHERE kind='action' "
            "ORDER BY rowid"):
        if args:
            answers.setdefault(args, []).append({"id": cid, "name": name, "status": status, "code": code})
    out: list[HelpInfo] = []
    for row_id, received_at, payload in conn.execute(
            "SELECT id, received_at, payload FROM downlink WHERE type='HelpRequest' ORDER BY id"):
        try:
            msg = decode(payload)
        except (DecodeError, TypeError):
            continue  # rows of an older station without payloads
        if not isinstance(msg, HelpRequest):
            continue
        info = HelpInfo(msg.id, msg.element, msg.reason, dict(msg.context), list(msg.responses), msg.t,
                        received_at, row_id, answers=answers.get(msg.id, []),
                        closed_by_final=any(f > row_id for f in final_rows))
        if msg.jpeg:
            path = snapshot_path(run_dir, msg.id)
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(msg.jpeg)
            info.jpeg_path = path
        out.append(info)
    return out
