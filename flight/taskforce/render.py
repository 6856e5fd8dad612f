"""Views of a live tree for people: text for the ground CLI, a graph for the rerun recording.

Both are built through :class:`shared.tree_mirror.TreeMirror` from a snapshot, so the flight
side and the ground's mirror render the same thing."""

from __future__ import annotations

from typing import Any

from flight.taskforce.engine import Engine
from flight.taskforce.report import snapshot
from shared.tree_mirror import TreeMirror

__all__ = ["mirror_of", "render_text", "graph"]


def mirror_of(engine: Engine) -> TreeMirror:
    m = TreeMirror()
    m.apply(snapshot(engine))
    return m


def _marks(engine: Engine) -> dict[str, str]:
    marks: dict[str, str] = {}
    for req in engine.pending_help():
        marks[req.asker] = f"HELP {req.id}: {req.reason}"
    for pc in engine.pending_confirmations():
        marks[pc.route.target.path] = f"CONFIRM {pc.id}: {pc.event.source}.{pc.event.name} (needs {pc.route.autonomy.label})"
    return marks


def render_text(engine: Engine) -> str:
    """The tree with live states, pending help requests and held transitions marked."""
    return mirror_of(engine).render_text(marks=_marks(engine))


def graph(engine: Engine) -> dict[str, list[dict[str, Any]]]:
    """``{"nodes": [...], "edges": [...]}`` for rerun GraphNodes / GraphEdges."""
    return mirror_of(engine).graph()
