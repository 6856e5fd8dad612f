"""Delivery endpoints over the emulator's channel model: exactly once, in order, whatever the link."""

from __future__ import annotations

import struct

import pytest

from shared.bundle import AckBundle, DataBundle, StreamAck, encode_bundle
from shared.delivery import (
    LAZY_ACK_S, MAX_INBOUND_BYTES, MAX_REORDER_BUNDLES, MAX_REORDER_BYTES, PRIORITY_CONTROL, PRIORITY_REPORT,
    LossEstimator, copies_for,
)
from shared.link_profile import LinkProfile, Outage
from scenarios.bench._linksim import LinkSim, direction

N = 200


def _profile(loss: float, outage: bool = True) -> LinkProfile:
    outages = (Outage(6.0, 40.0),) if outage else ()
    d = direction(1.28, loss=loss, dup=0.05, reorder=0.05, outages=outages)
    return LinkProfile("test", "<test>", d, d)


def _exchange(sim: LinkSim, restart_at: dict[int, str] | None = None) -> None:
    """200 commands up and 200 reports down, in two halves around the outage; optional
    restarts of a side after the i-th bundle of the second half was queued."""
    for i in range(N // 2):
        sim.ground.send(b"cmd-%d" % i)
        sim.flight.send(b"rep-%d" % i, stream=1)
        sim.clock.advance(0.02)
        sim.step()
    sim.run_until(lambda: False, 8.0)  # into the outage
    for i in range(N // 2, N):
        sim.ground.send(b"cmd-%d" % i)
        sim.flight.send(b"rep-%d" % i, stream=1)
        if restart_at and i in restart_at:
            sim.restart(restart_at[i])
        sim.step()

    def done() -> bool:
        return (len(sim.received["f"]) == N and len(sim.received["g"]) == N
                and sim.ground.pending() == 0 and sim.flight.pending() == 0)

    sim.run_until(done, 900.0)


def _check(sim: LinkSim) -> None:
    up = [d.payload for d in sim.received["f"]]
    down = [d.payload for d in sim.received["g"]]
    assert up == [b"cmd-%d" % i for i in range(N)]
    assert down == [b"rep-%d" % i for i in range(N)]
    assert not any(d.expired for d in sim.received["f"] + sim.received["g"])
    assert sim.ground.pending() == 0 and sim.flight.pending() == 0


@pytest.mark.parametrize("loss", [0.0, 0.1, 0.3, 0.5])
def test_exactly_once_in_order_through_loss_dup_reorder_and_outage(tmp_path, loss):
    sim = LinkSim(_profile(loss), tmp_path, seed=int(loss * 100) + 7)
    _exchange(sim)
    _check(sim)
    acked = {(o.stream, o.seq) for o in sim.outcomes["g"] if o.status == "acked"}
    assert len(acked) == N
    assert sim.up.counters.duplicated > 0 and sim.up.counters.reordered > 0
    assert sim.up.counters.dropped_outage > 0
    if loss:
        assert sim.up.counters.dropped_loss > 0


@pytest.mark.parametrize("loss", [0.1, 0.3])
def test_redundancy_follows_the_measured_loss(tmp_path, loss):
    sim = LinkSim(_profile(loss, outage=False), tmp_path, seed=11)
    sim.ground.estimate.loss_out = 0.0  # a profile that claims a clean link: it must learn
    for i in range(300):
        sim.ground.send(b"c%d" % i)
        sim.flight.send(b"r%d" % i)
        sim.run_until(lambda: False, 0.05)
    sim.run_until(lambda: sim.ground.pending() == 0 and sim.flight.pending() == 0, 600)
    for ep in (sim.ground, sim.flight):
        assert abs(ep.estimate.loss_out - loss) < 0.07, ep.stats()
        assert ep.stats()["copies_out"] == copies_for(ep.estimate.loss_out) > 1


@pytest.mark.parametrize("side", ["f", "g"])
def test_restart_mid_stream_loses_and_duplicates_nothing(tmp_path, side):
    sim = LinkSim(_profile(0.3), tmp_path, seed=3)
    _exchange(sim, restart_at={120: side, 150: side, 180: side})
    _check(sim)


def test_expired_bundle_reported_on_both_sides_and_stream_continues(tmp_path):
    d = direction(1.28, outages=(Outage(0.0, 30.0),))
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    sim.ground.send(b"short", lifetime=5)
    sim.ground.send(b"long", lifetime=3600)
    sim.run_until(lambda: len(sim.received["f"]) == 2 and sim.ground.pending() == 0, 300.0)
    got = [(d.seq, d.expired, d.payload) for d in sim.received["f"]]
    assert got == [(1, True, b""), (2, False, b"long")]
    statuses = {o.seq: o.status for o in sim.outcomes["g"]}
    assert statuses == {1: "expired", 2: "acked"}
    row = sim.ground.store.conn.execute("SELECT status FROM outbox WHERE seq=1").fetchone()
    assert row[0] == "expired"


def test_ack_time_of_a_control_bundle_is_one_rtt_on_a_clean_link(tmp_path):
    d = direction(1.28)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    for i in range(20):
        sim.ground.send(b"x%d" % i, priority=PRIORITY_CONTROL)
        sim.run_until(lambda: sim.ground.pending() == 0, 30.0)
    times = [o.t - o.first_tx for o in sim.outcomes["g"]]
    assert len(times) == 20
    assert max(times) <= 1.05 * 2.56
    assert sim.ground.stats()["retransmissions"] == 0


def test_reports_are_acked_together_within_the_lazy_hold_and_never_resent_for_it(tmp_path):
    # the flight's state reports every 2 s for a minute: the ground gathers their acks for up to
    # LAZY_ACK_S, so a few acks cover them all; none is retransmitted while its ack waits
    d = direction(1.28)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    start = sim.clock.now()
    for i in range(30):
        sim.flight.send(b"report-%d" % i, stream=PRIORITY_REPORT, priority=PRIORITY_REPORT)
        while sim.clock.now() < start + 2.0 * (i + 1):
            sim.step(until=start + 2.0 * (i + 1))
    sim.run_until(lambda: sim.flight.pending() == 0, 30.0)
    times = [o.t - o.first_tx for o in sim.outcomes["f"]]
    assert len(times) == 30 and sim.clock.now() - start < 90.0
    assert max(times) <= 2.56 * 1.05 + LAZY_ACK_S
    assert sim.ground.stats()["ack_bundles"] <= 30 // 2, sim.ground.stats()  # one ack per ~2.5 reports or fewer
    assert sim.flight.stats()["retransmissions"] == 0


def _genuine(sim: LinkSim, bundle: DataBundle | AckBundle, side: str = "g") -> bytes:
    """What ``side`` itself would put on the link for ``bundle`` (sealed with its own seal)."""
    return (sim.ground if side == "g" else sim.flight).seal.seal(encode_bundle(bundle))


def test_unauthenticated_input_is_refused_counted_and_takes_nothing(tmp_path, caplog):
    """Garbage, plaintext bundles taking the first sequence numbers, a forged ack claiming
    everything: all refused and counted, none acked or stored, no traceback; the genuine
    command that follows is delivered and acked as if they had never been."""
    d = direction(0.0)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    intruder = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path / "intruder")  # its own key "link"
    sim.flight.receive(b"\xc1garbage")
    sim.flight.receive(b"")
    for i in range(500):  # a flood with a plausible header: counted, its log lines bounded
        sim.flight.receive(b"\xa1\x04link" + struct.pack(">IQ", 1, 10**6 + i) + bytes(40))
    for seq in (1, 2, 3):  # sequence hijack
        sim.flight.receive(encode_bundle(DataBundle("g", 0, seq, 1000.0, 3600, 2, b"evil")))
        sim.flight.receive(intruder.ground.seal.seal(encode_bundle(DataBundle("g", 0, seq, 1000.0, 3600, 2, b"evil"))))
    sim.flight.service()
    sim.flight.send(b"report")
    sim.flight.service()
    forged_ack = AckBundle("g", 1, 0, (StreamAck(0, 2**63 - 1),))
    sim.flight.receive(encode_bundle(forged_ack))
    sim.flight.receive(intruder.ground.seal.seal(encode_bundle(forged_ack)))
    sim.flight.service()
    assert sim.flight.pending() == 1  # the forged acks acknowledged nothing
    sim.ground.send(b"ok")
    sim.run_until(lambda: len(sim.received["f"]) == 1 and len(sim.received["g"]) == 1, 10.0)
    assert [d.payload for d in sim.received["f"]] == [b"ok"] and [d.payload for d in sim.received["g"]] == [b"report"]
    sim.run_until(lambda: sim.flight.pending() == 0, 10.0)  # the report's ack may wait LAZY_ACK_S
    stats = sim.flight.stats()
    assert (stats["refused_not_sealed"], stats["refused_forged"]) == (6, 504), stats
    assert len([r for r in caplog.records if "forged" in r.getMessage()]) <= 10
    assert sim.flight.store.conn.execute("SELECT COUNT(*) FROM rx_buffer").fetchone()[0] == 0
    assert sim.flight.store.conn.execute("SELECT status FROM outbox").fetchall() == [("acked",)]
    assert not any(r.exc_info for r in caplog.records)


def test_what_waits_for_the_service_is_bounded(tmp_path):
    d = direction(0.0)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    blob = bytes(1024 * 1024)
    for _ in range(40):  # 40 MB arriving faster than the service runs
        sim.flight.receive(blob)
    sim.flight.receive(_genuine(sim, DataBundle("g", 0, 1, 1000.0, 3600, 2, b"late")))  # as if lost
    assert sim.flight.counters.refused_inbound_full == 40 - MAX_INBOUND_BYTES // len(blob) + 1
    sim.flight.service()
    assert sim.flight.stats()["refused_oversized"] == MAX_INBOUND_BYTES // len(blob)
    sim.ground.send(b"first")
    sim.run_until(lambda: len(sim.received["f"]) == 1, 10.0)
    assert [d.payload for d in sim.received["f"]] == [b"first"]


def test_integers_out_of_range_are_refused_and_the_batch_keeps_the_genuine_bundle(tmp_path, caplog):
    """Even from the genuine peer: a sequence number beyond SQLite's INTEGER, a NaN time, an ack
    beyond it; the genuine bundle that came in the same batch is delivered and acked."""
    d = direction(0.0)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    for bad in (DataBundle("g", 0, 2**63, 1000.0, 3600, 2, b"x"), DataBundle("g", 0, 2**64 - 1, 1000.0, 3600, 2, b"x"),
                DataBundle("g", 0, 1, float("nan"), 3600, 2, b"x"), DataBundle("g", 0, 1, 1e300, 3600, 2, b"x"),
                AckBundle("g", 5, 0, (StreamAck(0, 2**63),))):
        sim.flight.receive(_genuine(sim, bad))
    sim.flight.receive(_genuine(sim, DataBundle("g", 0, 1, 1000.0, 3600, 2, b"genuine")))
    sim.flight.service()
    assert sim.flight.counters.refused_malformed == 5
    sim.flight.consume(sim.received["f"].append)
    assert [(d.seq, d.payload) for d in sim.received["f"]] == [(1, b"genuine")]
    assert sim.flight.store.conn.execute("SELECT stream, cum FROM rx_cum").fetchall() == [(0, 1)]
    assert not any(r.exc_info for r in caplog.records)


def test_the_reorder_buffer_is_bounded_per_stream_in_bundles_and_bytes(tmp_path):
    d = direction(0.0)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    def size() -> int:
        return sum(p.stat().st_size for p in tmp_path.glob("f.db*"))

    before = size()
    payload = bytes(150 * 1024)
    for seq in range(1000, 1060):  # far ahead of the expected 1, 150 KB each
        sim.flight.receive(_genuine(sim, DataBundle("g", 0, seq, 1000.0, 3600, 0, payload)))
        sim.flight.service()
    for seq in range(2000, 2400):  # many small ones: the count bound
        sim.flight.receive(_genuine(sim, DataBundle("g", 1, seq, 1000.0, 3600, 0, b"s")))
    sim.flight.service()
    held = dict(sim.flight.store.conn.execute("SELECT stream, COUNT(*) FROM rx_buffer GROUP BY stream").fetchall())
    assert held == {0: MAX_REORDER_BYTES // len(payload), 1: MAX_REORDER_BUNDLES}
    assert sim.flight.counters.refused_reorder_full == 60 - held[0] + 400 - held[1]
    assert size() - before < 3 * 1024 * 1024, size() - before
    sim.ground.send(b"first")  # the stream goes on: the next expected bundle is always taken
    sim.run_until(lambda: len(sim.received["f"]) == 1, 10.0)
    assert [d.payload for d in sim.received["f"]] == [b"first"]


def test_loss_estimator_and_copies():
    est = LossEstimator(seed=0.0)
    for _ in range(200):
        est.add(7, 10)
    assert abs(est.p - 0.3) < 0.02
    assert [copies_for(p) for p in (0.0, 0.01, 0.1, 0.3, 0.5)] == [1, 1, 2, 4, 7]
