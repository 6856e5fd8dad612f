"""TaskForce engine figures: events dispatched per second through a 100-element block, and the
bytes of one state-change report on the wire."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from flight.taskforce.report import StateReporter, snapshot
from shared.clock import ManualClock
from shared.protocol import decode
from shared.states import ElementState
from shared.tree_mirror import TreeMirror, encode_change

LOOPS = 500
N_RELAYS = 99  # + the loop Task = 100 elements in the block


def ring_spec(n_relays: int = N_RELAYS, loops: int = LOOPS) -> BlockSpec:
    """A loop Task and ``n_relays`` relays in a ring: each pass dispatches n_relays + 1 events."""
    spec = BlockSpec("bench_ring")
    spec.add("loop", "repeat", times=loops)
    for i in range(n_relays):
        spec.add(f"r{i}", "relay")
    spec.connect("self.start", "loop.start")
    spec.connect("loop.again", "r0.start")
    for i in range(n_relays - 1):
        spec.connect(f"r{i}.done", f"r{i + 1}.start")
    spec.connect(f"r{n_relays - 1}.done", "loop.next")
    spec.connect("loop.done", "self.succeeded")
    return spec


def _events_per_s(journal: Path | None, reporter: bool, loops: int) -> tuple[float, int]:
    engine = Engine(build(ring_spec(loops=loops), "bench_ring", REGISTRY), ManualClock(), journal=journal)
    if reporter:
        StateReporter(engine, send=lambda b: None)
    t0 = time.perf_counter()
    engine.start()
    engine.run_until_idle(1000)
    dt = time.perf_counter() - t0
    assert engine.outcome == "succeeded", engine.outcome
    return engine.events_dispatched / dt, engine.events_dispatched


def run(quiet: bool = False) -> dict:
    eps, n = _events_per_s(None, False, LOOPS)
    eps_rep, _ = _events_per_s(None, True, LOOPS)
    with tempfile.TemporaryDirectory() as d:
        eps_j, nj = _events_per_s(Path(d) / "journal.jsonl", True, 200)
    # one state change as sent, and in a batch of 10, at a mission time 3 h after the epoch
    one = encode_change(0xFFFFFFFF, ElementState.WAITING_OPERATOR, 10_800.0, 0.0, 0xFFFF)  # largest fields
    engine = Engine(build(ring_spec(loops=1), "bench_ring", REGISTRY), ManualClock(10_800.0))
    engine.epoch = 0.0
    rep = StateReporter(engine, batch=True)
    engine.start()
    engine.run_until_idle(10)
    batch = rep.flush() or b""
    n_changes = len(decode(batch).changes)
    snap = snapshot(engine)
    mirror = TreeMirror()
    mirror.apply(snap)
    mirror.apply(batch)
    assert mirror.state("bench_ring") is ElementState.SUCCEEDED
    figures = {
        "events_per_s": round(eps),
        "events_per_s_with_reports": round(eps_rep),
        "events_per_s_with_journal": round(eps_j),
        "events": n,
        "state_change_bytes": len(one),
        "state_change_bytes_batched": round(len(batch) / n_changes, 2),
        "snapshot_bytes_100_elements": len(snap),
    }
    if not quiet:
        print("TaskForce engine (100-element block, relay ring)")
        print(f"  events dispatched             {n:>10}")
        print(f"  events/s (engine alone)       {figures['events_per_s']:>10}   target >= 50000")
        print(f"  events/s (+ state reports)    {figures['events_per_s_with_reports']:>10}")
        print(f"  events/s (+ journal, fsync per tick)   {figures['events_per_s_with_journal']:>6}")
        print(f"  state change, bytes           {figures['state_change_bytes']:>10}   target <= 48")
        print(f"  state change in a batch, B    {figures['state_change_bytes_batched']:>10}")
        print(f"  full tree snapshot, bytes     {figures['snapshot_bytes_100_elements']:>10}")
    return figures
