"""The journal: every event, delivery, state change, help request and operator command, one JSON
line each, appended to a file so that a killed flight process can resume its Block.

Each record is written with a single ``write`` on an unbuffered descriptor, so a SIGKILL loses
nothing already written (the kernel has it); a torn last line (power loss) is ignored on read.
``fsync`` policy (fsync guards against power loss, not SIGKILL): ``"tick"`` (default) syncs at
most once per engine tick, at its end, and at once for help requests, answers and operator
commands; ``"final"`` also syncs each record of a Task starting or ending; ``"always"`` syncs
every record; ``"never"`` leaves it to the OS.

Record kinds (``k``): ``hdr`` tree header, ``st`` state change (``p`` path, ``s`` state, ``in``
start payload, ``ev`` the outcome event it emits, ``prev`` state before a pause), ``ev`` event,
``dl`` delivery of route ``i`` of block ``b`` for event ``q``, ``hold``/``conf`` autonomy holds,
``mem`` a Task's own memory, ``smem`` a change of the engine's step memory (what steps learned
for later ones: :mod:`flight.taskforce.memory`), ``help``/``resp`` help requests and answers,
``op`` operator commands, ``aut`` autonomy level, ``restore`` a restart.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator

__all__ = ["Journal", "read_journal", "repair", "FSYNC_POLICIES"]

FSYNC_POLICIES = ("tick", "final", "always", "never")
_SYNC_KINDS = frozenset({"hdr", "help", "resp", "restore", "op"})


def _default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, (set, tuple)):
        return list(o)
    return repr(o)


class Journal:
    """Append-only JSON-lines journal."""

    def __init__(self, path: str | os.PathLike[str], *, fsync: str = "tick") -> None:
        if fsync not in FSYNC_POLICIES:
            raise ValueError(f"fsync policy must be one of {FSYNC_POLICIES}, got {fsync!r}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fsync = fsync
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        self.records = 0
        self._dirty = False

    def append(self, rec: dict[str, Any]) -> None:
        line = json.dumps(rec, separators=(",", ":"), default=_default) + "\n"
        os.write(self._fd, line.encode("utf-8"))
        self.records += 1
        self._dirty = True
        if self.fsync == "never":
            return
        if self.fsync == "always" or rec["k"] in _SYNC_KINDS or (
            self.fsync == "final" and rec["k"] == "st" and ("in" in rec or "ev" in rec)
        ):
            self.sync()

    def sync(self) -> None:
        """fsync if anything was written since the last sync (the engine calls it per tick)."""
        if self._dirty and self._fd >= 0 and self.fsync != "never":
            os.fsync(self._fd)
            self._dirty = False

    def close(self) -> None:
        if self._fd >= 0:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_journal(path: str | os.PathLike[str]) -> Iterator[dict[str, Any]]:
    """The records of a journal, skipping a torn last line."""
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    for i, raw in enumerate(lines):
        if not raw.strip():
            continue
        try:
            rec = json.loads(raw)
        except ValueError:
            if i >= len(lines) - 2:  # the last, incomplete line
                return
            raise ValueError(f"{path}:{i + 1}: corrupt journal record") from None
        yield rec


def repair(path: str | os.PathLike[str]) -> int:
    """Cut a torn last line (a write cut by power loss) so that appending goes on cleanly.
    Returns the bytes removed."""
    with open(path, "rb+") as f:
        data = f.read()
        if not data or data.endswith(b"\n"):
            return 0
        keep = data.rfind(b"\n") + 1
        f.truncate(keep)
        os.fsync(f.fileno())
        return len(data) - keep
