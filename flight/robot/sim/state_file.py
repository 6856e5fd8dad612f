"""One file holding the newest of a stream of snapshots, whole after a SIGKILL at any instant.

The sim host writes the world's state after every turn of the flight loop in which physics ran,
so it must cost microseconds, not the milliseconds of a write-and-rename. Each snapshot goes into
the older of two fixed slots with its sequence number and a CRC: a write cut part-way (a killed
process, a write torn at a page boundary) leaves the other slot, one snapshot older, to read.
No fsync: this guards against a killed process, not against power loss.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import msgpack

__all__ = ["StateFile", "SLOT_BYTES"]

SLOT_BYTES = 1 << 16  # a snapshot of the world is a few kB
_HEAD = struct.Struct("<4sQII")  # magic, sequence, payload length, crc32 of the payload
_MAGIC = b"R2WS"


class StateFile:
    """Write the newest snapshot (a msgpack-able mapping); read back the newest whole one."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        newest = self._slots()
        self._seq = max((seq for seq, _ in newest), default=0)

    def read(self) -> dict | None:
        """The newest whole snapshot, or None if there is none."""
        slots = self._slots()
        if not slots:
            return None
        return msgpack.unpackb(max(slots)[1], raw=False)

    def write(self, snapshot: dict) -> None:
        payload = msgpack.packb(snapshot, use_bin_type=True)
        if len(payload) > SLOT_BYTES - _HEAD.size:
            raise ValueError(f"a snapshot of {len(payload)} B does not fit a {SLOT_BYTES} B slot of {self.path}")
        if self._fd is None:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        self._seq += 1
        head = _HEAD.pack(_MAGIC, self._seq, len(payload), zlib.crc32(payload))
        os.pwrite(self._fd, head + payload, (self._seq % 2) * SLOT_BYTES)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _slots(self) -> list[tuple[int, bytes]]:
        """(sequence, payload) of each whole slot."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return []
        out = []
        for start in (0, SLOT_BYTES):
            head = data[start:start + _HEAD.size]
            if len(head) < _HEAD.size:
                continue
            magic, seq, length, crc = _HEAD.unpack(head)
            payload = data[start + _HEAD.size:start + _HEAD.size + length]
            if magic == _MAGIC and len(payload) == length and zlib.crc32(payload) == crc:
                out.append((seq, payload))
        return out
