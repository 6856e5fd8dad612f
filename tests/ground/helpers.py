"""A ground station database without the station process: the tables, a key, and downlink
messages recorded through the station's own :func:`ground.station.record_downlink`."""

from __future__ import annotations

from itertools import count
from pathlib import Path

from ground.console import Console
from ground.records import create_tables
from ground.station import record_downlink
from shared.auth import generate_key
from shared.clock import ManualClock
from shared.delivery import Delivery
from shared.protocol import Message, encode
from shared.store import Store


class GroundDB:
    def __init__(self, run_dir: Path, now: float = 100.0) -> None:
        self.run_dir = run_dir
        self.store = Store(run_dir / "ground.db")
        with self.store.transaction() as conn:
            create_tables(conn)
            self.store.put("station", {"clock": "wall", "profile": None, "run_id": run_dir.name})
        self.keys = run_dir / "keys"
        generate_key(self.keys, "test")
        self.clock = ManualClock(now)
        self._seq = count(1)

    def console(self) -> Console:
        return Console(self.run_dir, keys_dir=self.keys, clock=self.clock)

    def down(self, message: Message, created: float | None = None, stream: int = 1) -> None:
        """One message arriving now on ``stream``, as the station records it."""
        now = self.clock.now()
        d = Delivery(0, stream, next(self._seq), now - 1.28 if created is None else created, now, False,
                     encode(message))
        with self.store.transaction() as conn:
            record_downlink(conn, d)
