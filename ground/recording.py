"""The ground side's rerun recording: what the operator sent and what came down, as it arrived.

Beside the flight side's ``flight.rrd`` (what the robot knew), ``ground.rrd`` shows what the
operator could know and when: every command and operator action when it went on the link,
acknowledgements and rejections, state reports, events, help requests (with their snapshot
image) and the final report at their *arrival* time on the ``mission_time`` timeline, each with
its age (arrival - creation on board), the block tree as the ground mirrors it, and the link
emulator's counters as scalars. Same recording id as the flight's (the run id), so the two
line up in the viewer.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import rerun as rr

from shared.protocol import Ack, Event, FinalReport, HelpRequest, Message, Rejection, StateReport, TreeSnapshot
from shared.recording import Recording
from shared.states import element_id
from shared.tree_mirror import MirrorError, TreeMirror

__all__ = ["GroundRecorder", "recording_path", "review_files"]

_COLOURS = {
    "IDLE": (150, 150, 150), "RUNNING": (60, 140, 255), "SUCCEEDED": (40, 180, 80), "FAILED": (220, 50, 50),
    "PAUSED": (240, 180, 0), "WAITING_OPERATOR": (255, 120, 0), "ABORTED": (120, 0, 0), "SKIPPED": (110, 110, 180),
}
_COUNTERS = ("sent", "bytes_sent", "delivered", "bytes_delivered", "dropped", "duplicated", "queued")


def recording_path(run_dir: Path) -> Path:
    """``ground.rrd``, or ``ground-N.rrd`` if a station of this run already wrote one (a restart
    after a crash must not overwrite the recording of the pass so far)."""
    path = Path(run_dir) / "ground.rrd"
    n = 1
    while path.exists():
        path = Path(run_dir) / f"ground-{n}.rrd"
        n += 1
    return path


def review_files(run_dir: Path) -> list[Path]:
    """The run's recordings to open together: flight.rrd first, then the ground's (ground.rrd
    and any written after a restart)."""
    flight = sorted(Path(run_dir).glob("flight*.rrd"))
    ground = sorted(Path(run_dir).glob("ground*.rrd"), key=lambda p: (len(p.name), p.name))
    return [*flight, *ground]


class GroundRecorder:
    def __init__(self, run_dir: str | Path, run_id: str) -> None:
        self.path = recording_path(Path(run_dir))
        self.rec = Recording(run_id, self.path)
        self.mirror = TreeMirror()

    # ------------------------------------------------------------ uplink
    def sent(self, t: float, kind: str, name: str, command_id: str, args: dict[str, Any], size: int) -> None:
        """A command or operator action put on the link."""
        entity = "operator/actions" if kind == "action" else "operator/commands"
        self.rec.at(t).text(entity, f"{command_id} {name} queued ({size} B)", data=args)
        self.rec.scalar("operator/bytes_queued", size)

    # ------------------------------------------------------------ downlink
    def received(self, t: float, message: Message | None, *, created: float, size: int, kind: str) -> None:
        """One downlinked message at its arrival ``t`` (``message`` None if it did not decode)."""
        age = t - created
        self.rec.at(t)
        self.rec.scalar(f"downlink/age_s/{kind}", age)
        head = f"age {age:.2f} s, {size} B"
        if message is None:
            self.rec.text("downlink/malformed", f"{kind}: {head}", level="WARN")
        elif isinstance(message, Ack):
            self.rec.text("link/acks", f"ack {message.command_id} ({head})")
        elif isinstance(message, Rejection):
            self.rec.text("link/rejections", f"rejected {message.command_id}: {message.code} {message.detail} ({head})",
                          level="WARN")
        elif isinstance(message, (StateReport, TreeSnapshot)):
            self._tree(t, message, head)
        elif isinstance(message, HelpRequest):
            self.rec.text("help/requests", f"HELP {message.id} at {message.element}: {message.reason} ({head})",
                          level="WARN", data=message.context)
            if message.jpeg:
                self.rec.log("help/snapshot", rr.EncodedImage(contents=message.jpeg, media_type="image/jpeg"))
        elif isinstance(message, Event):
            data = {k: v for k, v in message.data.items() if not isinstance(v, bytes)}
            self.rec.text("downlink/events", f"{message.name} {message.element} ({head})", data=data)
            jpeg = message.data.get("jpeg")
            if message.name == "snapshot" and isinstance(jpeg, bytes):
                camera = str(message.data.get("camera", "camera"))
                self.rec.log(f"snapshots/{camera}", rr.EncodedImage(contents=jpeg, media_type="image/jpeg"))
        elif isinstance(message, FinalReport):
            self.rec.text("downlink/final", f"final report: {message.outcome} ({head})", data=message.figures)
        else:
            self.rec.text("downlink/other", f"{kind} ({head})")

    def _tree(self, t: float, message: StateReport | TreeSnapshot, head: str) -> None:
        try:
            self.mirror.apply(message)
        except MirrorError as exc:  # changes before the first snapshot: the text log still has them
            self.rec.text("tree/reports", f"{type(message).__name__} not mirrored: {exc} ({head})", level="DEBUG")
            return
        if isinstance(message, StateReport):
            paths = {element_id(p): p for p in self.mirror.nodes}
            lines = [f"{paths.get(c.element_id, f'#{c.element_id}')}={c.state.name}" for c in message.changes]
            self.rec.text("tree/reports", f"{', '.join(lines)} ({head})")
        else:
            self.rec.text("tree/reports", f"tree snapshot: {len(message.elements)} elements ({head})")
        graph = self.mirror.graph()
        nodes = graph["nodes"]
        self.rec.log("tree/graph", rr.GraphNodes(
            [n["id"] for n in nodes], labels=[n["label"] for n in nodes], positions=[n["position"] for n in nodes],
            colors=[_COLOURS[self.mirror.nodes[n["id"]].state.name] for n in nodes],
            radii=[8.0 if n["step"] else 4.0 for n in nodes]))
        self.rec.log("tree/graph", rr.GraphEdges([[e["src"], e["dst"]] for e in graph["edges"] if e["kind"] == "contains"],
                                                 graph_type="directed"))

    # ------------------------------------------------------------ the link
    def counters(self, t: float, counters: dict[str, Any]) -> None:
        """The link emulator's counters (messages and bytes per direction) as scalars."""
        self.rec.at(t)
        for direction in ("up", "down"):
            c = counters.get(direction)
            if not isinstance(c, dict):
                continue
            for key in _COUNTERS:
                if isinstance(c.get(key), (int, float)) and not isinstance(c.get(key), bool):
                    self.rec.scalar(f"link/{direction}/{key}", c[key])

    def close(self) -> None:
        self.rec.close()
