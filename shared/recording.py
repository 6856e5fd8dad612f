"""Rerun recordings for post-pass review, one per side, on one shared timeline.

Both sides write an ``.rrd`` file with the run's id as rerun's recording id and the mission
clock as the ``mission_time`` timeline, so ``rerun flight.rrd ground.rrd`` shows the two sides
of one pass side by side. Nothing here opens a viewer: files only (no network)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import rerun as rr

TIMELINE = "mission_time"


class Recording:
    """A rerun recording stream saved to ``path`` and stamped on the mission timeline."""

    def __init__(self, app_id: str, run_id: str, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.stream = rr.RecordingStream(app_id, recording_id=run_id)
        self.stream.save(str(self.path))

    def at(self, t: float) -> "Recording":
        """Set the mission time for what is logged next."""
        self.stream.set_time(TIMELINE, duration=float(t))
        return self

    def log(self, entity: str, archetype: Any, *, static: bool = False) -> None:
        self.stream.log(entity, archetype, static=static)

    def columns(self, entity: str, times: Any, columns: Any) -> None:
        """Many samples of one entity at once (``times`` on the mission timeline): one call per
        batch instead of one per sample, for what is logged at the control rate."""
        rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=times)], columns=columns,
                        recording=self.stream)

    def text(self, entity: str, text: str, *, level: str = "INFO", data: dict[str, Any] | None = None) -> None:
        """A line in a text log; ``data`` is appended as compact JSON for searching."""
        body = text if not data else f"{text} {json.dumps(data, default=str, separators=(',', ':'))}"
        self.stream.log(entity, rr.TextLog(body, level=level))

    def scalar(self, entity: str, value: float) -> None:
        self.stream.log(entity, rr.Scalars(float(value)))

    def close(self) -> None:
        self.stream.flush()
        self.stream.disconnect()
