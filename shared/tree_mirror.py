"""The ground's mirror of a running TaskForce tree, and the encoders the flight side uses.

FlexBE mirrors a whole behaviour on the operator station from tiny messages; so do we. The
flight side sends the full tree (a :class:`shared.protocol.TreeSnapshot`: paths, types, states,
subscriptions) when a Block starts or on request, and otherwise one small
:class:`shared.protocol.StateReport` per state change: ``(element_id u32, state, dt, seq)``
where the element id is :func:`shared.states.element_id` of the dotted path (the mirror
recomputes it from a snapshot's paths), ``dt`` is in coarse units (0.1 s) since the snapshot's
epoch, and ``seq`` (16 bits, wrapping) orders changes, so a late or duplicated one never undoes
a newer one. These are ordinary protocol messages (one wire format, validated by
:func:`shared.protocol.decode`); a single change is about 20 bytes, under 48 with its bundle.

This module imports nothing of flight/ or ground/: the flight side encodes with it, the ground
side decodes and mirrors with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from shared.codec import DecodeError
from shared.protocol import (
    SEQ_MOD, TIME_UNIT_S, Message, StateChange, StateReport, TreeEdge, TreeElement, TreeSnapshot, decode as _decode,
    encode,
)
from shared.states import ElementState, element_id

__all__ = [
    "TIME_UNIT_S", "SEQ_MOD", "change", "encode_change", "encode_changes", "snapshot_message", "encode_snapshot",
    "decode", "TreeMirror", "MirrorError",
]

_MAX_U32 = 0xFFFFFFFF
# the outline layout of :meth:`TreeMirror.graph`: indent and row height, a column's width, and
# how many rows a column may have per column of width (about square for a tree of ~50 elements)
GRAPH_INDENT, GRAPH_ROW, GRAPH_COLUMN, GRAPH_ROWS_PER_COLUMN_WIDTH = 24.0, 24.0, 260.0, 6.0
_SYMBOL = {
    ElementState.IDLE: " ", ElementState.RUNNING: ">", ElementState.SUCCEEDED: "+", ElementState.FAILED: "x",
    ElementState.PAUSED: "=", ElementState.WAITING_OPERATOR: "?", ElementState.ABORTED: "!", ElementState.SKIPPED: "-",
}


class MirrorError(ValueError):
    """A message the mirror cannot use (malformed, or a change before any snapshot)."""


def _coarse(t: float, epoch: float) -> int:
    return max(0, min(_MAX_U32, int(round((t - epoch) / TIME_UNIT_S))))


def _newer(a: int, b: int) -> bool:
    """Serial-number order on 16 bits: a comes after b."""
    return a != b and (a - b) % SEQ_MOD < SEQ_MOD // 2


def change(eid: int, state: ElementState | int, t: float, epoch: float, seq: int = 0) -> StateChange:
    return StateChange(eid, ElementState(state), _coarse(t, epoch), seq % SEQ_MOD)


def encode_change(eid: int, state: ElementState | int, t: float, epoch: float, seq: int = 0) -> bytes:
    """One change as a complete StateReport message."""
    return encode(StateReport([change(eid, state, t, epoch, seq)]))


def encode_changes(changes: list[tuple[int, int, float, int]], epoch: float) -> bytes:
    """Several changes ``(eid, state, t, seq)`` in one StateReport."""
    return encode(StateReport([change(e, s, t, epoch, q) for e, s, t, q in changes]))


def snapshot_message(epoch: float, autonomy: int, seq: int, elements: list[tuple[str, str, str, int]],
                     edges: list[tuple[str, str, str, str, int]], *, t: float | None = None) -> TreeSnapshot:
    return TreeSnapshot(float(epoch if t is None else t), float(epoch), int(autonomy), seq % SEQ_MOD,
                        [TreeElement(p, ty, k, ElementState(st)) for p, ty, k, st in elements],
                        [TreeEdge(*e) for e in edges])


def encode_snapshot(epoch: float, autonomy: int, seq: int, elements: list[tuple[str, str, str, int]],
                    edges: list[tuple[str, str, str, str, int]], *, t: float | None = None) -> bytes:
    return encode(snapshot_message(epoch, autonomy, seq, elements, edges, t=t))


def decode(data: bytes) -> StateReport | TreeSnapshot:
    """A tree message (StateReport or TreeSnapshot), validated; MirrorError otherwise."""
    try:
        msg = _decode(data)
    except DecodeError as exc:
        raise MirrorError(f"undecodable tree message: {exc}") from None
    if not isinstance(msg, (StateReport, TreeSnapshot)):
        raise MirrorError(f"not a tree message: {type(msg).__name__}")
    return msg


@dataclass
class MirrorNode:
    path: str
    type: str
    kind: str  # "task" | "block"
    state: ElementState
    t: float = 0.0
    seq: int = 0  # of the last change applied

    @property
    def depth(self) -> int:
        return self.path.count(".")

    @property
    def name(self) -> str:
        return self.path.rsplit(".", 1)[-1]


@dataclass
class TreeMirror:
    """The tree as the ground sees it: a snapshot, then changes applied as they arrive."""

    nodes: dict[str, MirrorNode] = field(default_factory=dict)
    edges: list[tuple[str, str, str, str, int]] = field(default_factory=list)
    epoch: float | None = None
    autonomy: int = 0
    unknown_ids: int = 0  # changes for elements the snapshot does not have (ask for a new one)
    _by_id: dict[int, MirrorNode] = field(default_factory=dict)

    @property
    def needs_snapshot(self) -> bool:
        return self.epoch is None or self.unknown_ids > 0

    def apply(self, message: bytes | Message) -> None:
        """Apply one message (snapshot or changes), as bytes or decoded."""
        msg = decode(message) if isinstance(message, (bytes, bytearray, memoryview)) else message
        if isinstance(msg, TreeSnapshot):
            self._snapshot(msg)
        elif isinstance(msg, StateReport):
            for c in msg.changes:
                self._change(c)
        else:
            raise MirrorError(f"not a tree message: {type(msg).__name__}")

    def _snapshot(self, msg: TreeSnapshot) -> None:
        before = (msg.seq - 1) % SEQ_MOD
        nodes = {e.path: MirrorNode(e.path, e.type, e.kind, ElementState(e.state), seq=before) for e in msg.elements}
        self.nodes = nodes
        self._by_id = {element_id(p): n for p, n in nodes.items()}
        self.edges = [tuple(e) for e in msg.edges]  # type: ignore[misc]
        self.epoch = msg.epoch
        self.autonomy = msg.autonomy
        self.unknown_ids = 0

    def _change(self, c: StateChange) -> None:
        if self.epoch is None:
            raise MirrorError("a state change before any snapshot")
        node = self._by_id.get(c.element_id)
        if node is None:
            self.unknown_ids += 1
            return
        if _newer(c.seq, node.seq):  # late or repeated changes never undo newer ones
            node.state, node.t, node.seq = c.state, c.t(self.epoch), c.seq

    def state(self, path: str) -> ElementState:
        return self.nodes[path].state

    # ---- views
    def render_text(self, *, marks: dict[str, str] | None = None) -> str:
        """An indented tree, one element a line: ``[>] plan (plan_arm) RUNNING``."""
        lines = []
        for n in self.nodes.values():
            extra = f"  {marks[n.path]}" if marks and n.path in marks else ""
            lines.append(f"{'  ' * n.depth}[{_SYMBOL[n.state]}] {n.name} ({n.type}) {n.state.name}{extra}")
        return "\n".join(lines)

    def rich_tree(self):  # noqa: ANN201 - rich.tree.Tree
        """The same tree for a rich console, states in colour."""
        from rich.tree import Tree

        colour = {ElementState.RUNNING: "bold cyan", ElementState.SUCCEEDED: "green", ElementState.FAILED: "red",
                  ElementState.PAUSED: "yellow", ElementState.WAITING_OPERATOR: "bold magenta",
                  ElementState.ABORTED: "red", ElementState.SKIPPED: "dim", ElementState.IDLE: "dim"}
        root: Tree | None = None
        branches: dict[str, Tree] = {}
        for n in self.nodes.values():
            label = f"[{colour[n.state]}]{n.name}[/] [dim]({n.type})[/] {n.state.name.lower()}"
            parent = n.path.rsplit(".", 1)[0] if "." in n.path else None
            if parent is None or parent not in branches:
                root = branches[n.path] = Tree(label)
            else:
                branches[n.path] = branches[parent].add(label)
        return root

    def _shown(self) -> list[MirrorNode]:
        """The elements the graph draws, in tree order: the mission and its steps, and the parts
        of each element that has started (a step still to come, or a branch the mission never
        took, stays one row)."""
        shown: dict[str, MirrorNode] = {}
        for p, n in self.nodes.items():
            parent = p.rsplit(".", 1)[0] if "." in p else None
            if (parent is None or "." not in parent
                    or (parent in shown and shown[parent].state is not ElementState.IDLE)):
                shown[p] = n
        return list(shown.values())

    def _outline(self, rows: list[MirrorNode]) -> list[list[float]]:
        """Positions of ``rows`` (tree order) as an outline, one row each, indented by depth,
        wrapped into a few columns (a new column only at a top-level step) so a tree of tens of
        elements stays about as wide as it is tall."""
        columns = max(1, math.ceil(math.sqrt(len(rows) / GRAPH_ROWS_PER_COLUMN_WIDTH)))
        per_column = math.ceil(len(rows) / columns)
        out, column, row = [], 0, 0
        for n in rows:
            if n.depth == 1 and row >= per_column and column < columns - 1:
                column, row = column + 1, 0
            out.append([GRAPH_COLUMN * column + GRAPH_INDENT * n.depth, GRAPH_ROW * row])
            row += 1
        return out

    def running_steps(self) -> set[str]:
        """The elements running (or waiting for the operator) with no running element inside:
        the step being worked on, not every Block above it."""
        live = [p for p, n in self.nodes.items() if n.state in (ElementState.RUNNING, ElementState.WAITING_OPERATOR)]
        return {p for p in live if not any(q.startswith(p + ".") for q in live)}

    def graph(self) -> dict[str, list[dict[str, Any]]]:
        """Nodes and edges (containment and subscriptions) for rerun's GraphNodes/GraphEdges;
        each node's ``position`` lays the tree out as an outline (one row per element in tree
        order, indented by depth; an element not yet started hides its parts), ``step`` marks the
        running step."""
        steps = self.running_steps()
        rows = self._shown()
        nodes = [{"id": n.path, "label": f"{n.name}: {n.state.name.lower()}", "type": n.type, "kind": n.kind,
                  "state": int(n.state), "step": n.path in steps, "position": xy}
                 for n, xy in zip(rows, self._outline(rows))]
        drawn = {n.path for n in rows}
        edges: list[dict[str, Any]] = []
        for n in rows:
            if "." in n.path:
                edges.append({"src": n.path.rsplit(".", 1)[0], "dst": n.path, "kind": "contains", "label": ""})
        for src, event, dst, handler, autonomy in self.edges:
            if src not in drawn or dst not in drawn:
                continue
            edges.append({"src": src, "dst": dst, "kind": "subscription", "label": f"{event} -> {handler}",
                          "autonomy": autonomy})
        return {"nodes": nodes, "edges": edges}
