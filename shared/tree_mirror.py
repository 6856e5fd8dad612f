"""The ground's mirror of a running TaskForce tree, and the wire format that feeds it.

FlexBE mirrors a whole behaviour on the operator station from tiny messages; so do we. The
flight side sends the full tree (paths, types, states, subscriptions) only on request, and
otherwise one small message per state change: ``(element_id u32, state, time, seq)`` where the
element id is :func:`shared.states.element_id` of the dotted path (the mirror recomputes it
from a snapshot's paths), the time is in coarse units (0.1 s) since the snapshot's epoch, and
``seq`` (16 bits, wrapping) orders changes, so a late or duplicated one never undoes a newer one.

Messages (msgpack arrays):

* ``[1, eid, state, dt, seq]`` -- one state change (10 to 16 bytes);
* ``[2, [[eid, state, dt, seq], ...]]`` -- several changes in one message;
* ``[3, epoch, autonomy, seq, [[path, type, kind, state], ...], [[src, event, dst, handler, autonomy], ...]]``
  -- the full tree; ``seq`` is that of the next change.
  -- the full tree.

This module imports nothing of flight/ or ground/: the flight side encodes with it, the ground
side decodes and mirrors with it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import msgpack

from shared.states import ElementState, element_id

__all__ = [
    "TIME_UNIT_S", "KIND_CHANGE", "KIND_CHANGES", "KIND_SNAPSHOT",
    "encode_change", "encode_changes", "encode_snapshot", "decode", "TreeMirror", "MirrorError",
]

TIME_UNIT_S = 0.1
KIND_CHANGE, KIND_CHANGES, KIND_SNAPSHOT = 1, 2, 3
_MAX_U32 = 0xFFFFFFFF
SEQ_MOD = 1 << 16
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


def encode_change(eid: int, state: ElementState | int, t: float, epoch: float, seq: int = 0) -> bytes:
    return msgpack.packb([KIND_CHANGE, eid, int(state), _coarse(t, epoch), seq % SEQ_MOD])


def encode_changes(changes: list[tuple[int, int, float, int]], epoch: float) -> bytes:
    return msgpack.packb([KIND_CHANGES, [[e, int(s), _coarse(t, epoch), q % SEQ_MOD] for e, s, t, q in changes]])


def encode_snapshot(epoch: float, autonomy: int, seq: int, elements: list[tuple[str, str, str, int]],
                    edges: list[tuple[str, str, str, str, int]]) -> bytes:
    return msgpack.packb([KIND_SNAPSHOT, float(epoch), int(autonomy), seq % SEQ_MOD,
                          [list(e) for e in elements], [list(e) for e in edges]])


def decode(data: bytes) -> list[Any]:
    """The message as a list, checked for shape; MirrorError otherwise."""
    try:
        msg = msgpack.unpackb(data, raw=False, strict_map_key=True, max_str_len=4096, max_bin_len=0,
                              max_array_len=100_000, max_map_len=64, max_ext_len=0)
    except (ValueError, msgpack.UnpackException) as exc:
        raise MirrorError(f"undecodable tree message: {exc}") from None
    if not isinstance(msg, list) or not msg or msg[0] not in (KIND_CHANGE, KIND_CHANGES, KIND_SNAPSHOT):
        raise MirrorError("not a tree message")
    return msg


def _state(v: Any) -> ElementState:
    try:
        return ElementState(v)
    except ValueError:
        raise MirrorError(f"unknown element state {v!r}") from None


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

    def apply(self, data: bytes) -> None:
        """Apply one message (snapshot or changes)."""
        msg = decode(data)
        try:
            if msg[0] == KIND_SNAPSHOT:
                self._snapshot(msg)
            elif msg[0] == KIND_CHANGE:
                self._change(msg[1], msg[2], msg[3], msg[4])
            else:
                for eid, st, dt, seq in msg[1]:
                    self._change(eid, st, dt, seq)
        except (TypeError, IndexError) as exc:
            raise MirrorError(f"malformed tree message: {exc}") from None

    def _snapshot(self, msg: list[Any]) -> None:
        _, epoch, autonomy, seq, elements, edges = msg
        nodes = {}
        for path, type_, kind, st in elements:
            nodes[path] = MirrorNode(str(path), str(type_), str(kind), _state(st), seq=(int(seq) - 1) % SEQ_MOD)
        self.nodes = nodes
        self._by_id = {element_id(p): n for p, n in nodes.items()}
        self.edges = [tuple(e) for e in edges]  # type: ignore[misc]
        self.epoch = float(epoch)
        self.autonomy = int(autonomy)
        self.unknown_ids = 0

    def _change(self, eid: int, st: int, dt: int, seq: int) -> None:
        if self.epoch is None:
            raise MirrorError("a state change before any snapshot")
        node = self._by_id.get(eid)
        if node is None:
            self.unknown_ids += 1
            return
        if _newer(int(seq), node.seq):  # late or repeated changes never undo newer ones
            node.state, node.t, node.seq = _state(st), self.epoch + dt * TIME_UNIT_S, int(seq)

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

    def graph(self) -> dict[str, list[dict[str, Any]]]:
        """Nodes and edges (containment and subscriptions) for rerun's GraphNodes/GraphEdges."""
        nodes = [{"id": p, "label": f"{n.name}\n{n.state.name.lower()}", "type": n.type, "kind": n.kind,
                  "state": int(n.state)} for p, n in self.nodes.items()]
        edges: list[dict[str, Any]] = []
        for p in self.nodes:
            if "." in p:
                edges.append({"src": p.rsplit(".", 1)[0], "dst": p, "kind": "contains", "label": ""})
        for src, event, dst, handler, autonomy in self.edges:
            edges.append({"src": src, "dst": dst, "kind": "subscription", "label": f"{event} -> {handler}",
                          "autonomy": autonomy})
        return {"nodes": nodes, "edges": edges}
