"""Compact state reports, the ground's mirror, the text and graph views."""

from __future__ import annotations

import msgpack
import pytest

from flight.taskforce.render import graph, render_text
from flight.taskforce.report import StateReporter, snapshot
from shared.bundle import DataBundle, encode_bundle
from shared.protocol import StateReport, decode
from shared.states import ElementState as S
from shared.states import element_id
from shared.tree_mirror import MirrorError, TreeMirror, encode_change
from tests.taskforce.helpers import engine_for, states
from tests.taskforce.test_watchers import plan_block


def test_the_mirror_follows_the_engine_from_a_snapshot_and_changes():
    eng, clock, _ = engine_for(plan_block(fail_times=5))
    rep = StateReporter(eng)
    mirror = TreeMirror()
    mirror.apply(snapshot(eng))  # the ground asks once
    eng.start()
    clock.advance(12.34)
    eng.run_until_idle(50)
    assert rep.outbox and max(len(m) for m in rep.outbox) <= 48
    for msg in rep.outbox:
        mirror.apply(msg)
    assert {p: n.state.name for p, n in mirror.nodes.items()} == states(eng)
    assert mirror.state("affordance_task") is S.PAUSED
    assert abs(mirror.nodes["affordance_task.watcher"].t - 12.3) < 1e-6  # 0.1 s units
    text = render_text(eng)
    assert "[=] affordance_task (affordance_task) PAUSED" in text
    assert "    " not in text.splitlines()[1][:4] and "plan (flaky) FAILED" in text
    assert "HELP h1: 5 failed plans" in text


def test_a_state_change_is_a_few_tens_of_bytes_at_most():
    worst = encode_change(0xFFFFFFFF, S.WAITING_OPERATOR, 400 * 86400.0, 0.0, 65535)  # 400 days in
    assert len(worst) <= 20
    kind, version, [[eid, st, dt, seq]] = msgpack.unpackb(worst)
    assert (kind, eid, st, dt, seq) == (StateReport.TYPE, 0xFFFFFFFF, int(S.WAITING_OPERATOR), 400 * 864000, 65535)
    bundle = DataBundle("f", 1, 2**32 - 1, 400 * 86400.0, 3600, 1, worst, tx=1, copy=0, copies=1)
    assert len(encode_bundle(bundle)) <= 48


def test_batched_changes_and_late_ones_do_not_undo_newer_states():
    eng, clock, _ = engine_for(plan_block(fail_times=0))
    rep = StateReporter(eng, batch=True)
    mirror = TreeMirror()
    mirror.apply(snapshot(eng))
    eng.start()
    eng.run_until_idle(50)
    changes = len(rep._pending)
    batch = rep.flush()
    assert rep.flush() is None
    mirror.apply(batch)
    assert mirror.state("affordance_task") is S.SUCCEEDED
    sent = decode(batch).changes
    assert len({c.element_id for c in sent}) == len(sent) < changes  # each element's last change only
    last = next(c for c in sent if c.element_id == element_id("affordance_task"))
    assert last.state is S.SUCCEEDED
    late = (last.seq - 1) % 65536  # an older change of it, arriving late
    mirror.apply(encode_change(last.element_id, S.RUNNING, 0.0, eng.epoch, late))
    assert mirror.state("affordance_task") is S.SUCCEEDED
    stale = TreeMirror()
    stale.apply(snapshot(eng))
    stale.apply(batch)  # changes from before the snapshot change nothing
    assert {p: n.state for p, n in stale.nodes.items()} == {p: n.state for p, n in mirror.nodes.items()}


def test_the_mirror_refuses_bad_messages_and_notices_unknown_elements():
    m = TreeMirror()
    with pytest.raises(MirrorError):
        m.apply(encode_change(1, S.RUNNING, 0.0, 0.0))  # before a snapshot
    for bad in (b"\xc1", msgpack.packb({"a": 1}), msgpack.packb([9]), msgpack.packb([1, 2])):
        with pytest.raises(MirrorError):
            m.apply(bad)
    eng, _, _ = engine_for(plan_block(fail_times=0))
    m.apply(snapshot(eng))
    assert not m.needs_snapshot
    m.apply(encode_change(12345, S.RUNNING, 0.0, 0.0))
    assert m.needs_snapshot
    with pytest.raises(MirrorError):
        m.apply(msgpack.packb([StateReport.TYPE, 1, [[element_id("affordance_task"), 99, 0, 7]]]))


def test_graph_form_has_nodes_containment_and_subscriptions():
    eng, _, _ = engine_for(plan_block(fail_times=0))
    g = graph(eng)
    ids = {n["id"] for n in g["nodes"]}
    assert ids == set(eng.by_path)
    assert all(e["src"] in ids and e["dst"] in ids for e in g["edges"])
    subs = [e for e in g["edges"] if e["kind"] == "subscription"]
    assert {"src": "affordance_task.watcher", "dst": "affordance_task.plan", "kind": "subscription",
            "label": "replan -> start", "autonomy": 0} in subs
    assert sum(e["kind"] == "contains" for e in g["edges"]) == len(ids) - 1
    assert TreeMirror().rich_tree() is None  # nothing before a snapshot
