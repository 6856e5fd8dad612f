"""Rerun recordings for post-pass review, one per side, on one shared timeline.

Both sides write an ``.rrd`` file under one application id with the run's id as rerun's
recording id and the mission clock as the ``mission_time`` timeline, so ``rerun flight.rrd
ground.rrd`` opens them as one recording of the pass. Each file carries the review layout
(:func:`review_blueprint`): the robot's body posed by its own encoders with the templates and
planned paths, both head cameras with the templates drawn over them, the block tree laid out
as a tree, the help requests and the operator's actions as one log, the wrist forces. Nothing
here opens a viewer: files only (no network)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "mission_time"
APP_ID = "r2"  # both sides: one application, one recording per run

# Entities the review layout shows (the flight's under world/ and taskforce/, the ground's beside them).
CAMERAS = ("head_left", "head_right")
BLOCK_TREE = "taskforce/graph"
WRIST_FORCE = "robot/wrist_force"
TIMELINE_LOGS = ("taskforce/help", "taskforce/events", "help/requests", "operator/**", "downlink/final",
                 "link/rejections")


def review_blueprint() -> rrb.Blueprint:
    """The post-pass layout: 3D scene and both cameras on the left; the block tree, the help and
    operator log and the wrist forces on the right."""
    off = {"enabled": False}
    cameras = [rrb.Spatial2DView(origin=f"world/cameras/{c}", name=c,
                                 contents=["$origin/**", "world/templates/**", "world/plans/**"]) for c in CAMERAS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="robot, templates and plans",
                                  contents=["world/**", "- world/cameras/*/image"],
                                  eye_controls=rrb.archetypes.EyeControls3D(
                                      position=[-0.6, 2.4, 2.6], look_target=[1.7, 0.0, 1.0], eye_up=[0, 0, 1])),
                rrb.Horizontal(*cameras),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.GraphView(origin=BLOCK_TREE, name="block tree",
                              force_link=rrb.archetypes.ForceLink(**off),
                              force_many_body=rrb.archetypes.ForceManyBody(**off),
                              force_position=rrb.archetypes.ForcePosition(**off),
                              force_collision_radius=rrb.archetypes.ForceCollisionRadius(**off),
                              force_center=rrb.archetypes.ForceCenter(**off)),
                rrb.TextLogView(origin="/", contents=list(TIMELINE_LOGS), name="help requests and operator actions"),
                rrb.TimeSeriesView(origin=WRIST_FORCE, name="wrist force (N)"),
                row_shares=[3, 2, 1],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, play_state="following", state="collapsed"),  # opens at the pass's end
        collapse_panels=True,
    )


class Recording:
    """A rerun recording stream saved to ``path`` and stamped on the mission timeline."""

    def __init__(self, run_id: str, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.stream = rr.RecordingStream(APP_ID, recording_id=run_id)
        self.stream.save(str(self.path), default_blueprint=review_blueprint())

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
