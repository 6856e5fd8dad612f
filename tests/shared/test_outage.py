"""Outage-aware delivery on the emulator's channel model and a ManualClock: an outage is not
loss, is probed rather than flooded, a big message goes once per contact, delivery resumes
about a round trip after the link does, and a contact plan is honoured."""

from __future__ import annotations

import pytest

from link_emulator.channel import Channel
from scenarios.bench._linksim import LinkSim, direction
from shared.clock import ManualClock
from shared.delivery import BIG_BUNDLE_BYTES, copies_for
from shared.link_profile import LinkProfile, Outage
from shared.outage import ContactPlan, PlannedGap

START = 1000.0  # LinkSim's clock and the channels' origin


def _sim(tmp_path, *, loss: float = 0.0, outage: tuple[float, float] | None = None, up: float = 1.28,
         down: float = 1.28, plan: ContactPlan | None = None, seed: int = 1) -> LinkSim:
    outages = (Outage(*outage),) if outage else ()
    profile = LinkProfile(
        "t", "<t>", direction(up, loss=loss, outages=outages), direction(down, loss=loss, outages=outages),
        contact_plan=plan or ContactPlan(),
    )
    return LinkSim(profile, tmp_path, seed=seed)


def _run(sim: LinkSim, until: float) -> None:
    """Run the link to mission time ``until`` exactly (the event loop never jumps past it)."""
    while sim.clock.now() < until:
        if not sim.step(until=until):
            sim.clock.advance(until - sim.clock.now())


def _sizes_offered(channel: Channel, log: list[tuple[float, int, str]]):
    """Record (time, size, fate) of every message offered to ``channel``."""
    offer = channel.offer

    def recording(payload: bytes, now: float | None = None):
        fate = offer(payload, now)
        log.append((channel.clock.now(), len(payload), fate))
        return fate

    channel.offer = recording  # type: ignore[method-assign]


def _exchange_around_outage(sim: LinkSim, out_start: float, out_end: float) -> None:
    """Traffic while the link is up (ending a second before the outage), 30 bundles each way
    put on the link just as the outage begins (their first round is lost to it), more inside
    it, and all of it delivered after."""
    sent = 0
    while sim.clock.now() < out_start - 1.5:
        sim.ground.send(b"up-c%d" % sent)
        sim.flight.send(b"up-r%d" % sent, stream=1)
        sent += 1
        _run(sim, sim.clock.now() + 0.5)
    _run(sim, out_start + 0.05)
    for i in range(30):
        sim.ground.send(b"late-c%d" % i)
        sim.flight.send(b"late-r%d" % i, stream=1)
    sim.step()
    _run(sim, (out_start + out_end) / 2)
    for i in range(10):
        sim.ground.send(b"mid-c%d" % i)
        sim.flight.send(b"mid-r%d" % i, stream=1)
    sim.run_until(lambda: sim.ground.pending() == 0 and sim.flight.pending() == 0, out_end - sim.clock.now() + 120)
    assert sim.ground.pending() == 0 and sim.flight.pending() == 0
    ours = [[d.payload for d in sim.received[side] if d.payload.startswith((b"up-", b"late-", b"mid-"))]
            for side in ("f", "g")]
    assert len(ours[0]) == len(set(ours[0])) == len(ours[1]) == len(set(ours[1])) == sent + 40


def test_an_outage_is_not_counted_as_loss(tmp_path):
    sim = _sim(tmp_path, outage=(40.0, 120.0))
    _exchange_around_outage(sim, START + 40, START + 160)
    for ep in (sim.ground, sim.flight):
        assert ep.stats()["outages"] >= 1  # it was seen as an outage...
        assert ep.estimate.loss_in.p < 0.01, ep.stats()  # ...and not learnt as loss
        assert ep.stats()["copies_out"] == 1


def test_redundancy_stays_capped_by_the_loss_measured_while_up(tmp_path):
    sim = _sim(tmp_path, loss=0.2, outage=(40.0, 120.0), seed=5)
    for i in range(100):  # the estimates learn the link while it is up
        sim.ground.send(b"c%d" % i)
        sim.flight.send(b"r%d" % i, stream=1)
        _run(sim, sim.clock.now() + 0.2)
    _run(sim, START + 36)
    before = {ep.name: ep.estimate.loss_in.p for ep in (sim.ground, sim.flight)}
    cap = max(copies_for(p) for p in before.values())
    _exchange_around_outage(sim, START + 40, START + 160)
    for ep in (sim.ground, sim.flight):
        assert ep.stats()["outages"] >= 1
        assert abs(ep.estimate.loss_in.p - before[ep.name]) < 0.05, (before, ep.stats())
        assert ep.stats()["copies_out"] <= cap


def test_an_outage_is_probed_not_flooded(tmp_path):
    sim = _sim(tmp_path, outage=(20.0, 300.0))
    down: list[tuple[float, int, str]] = []
    up: list[tuple[float, int, str]] = []
    _sizes_offered(sim.down, down)
    _sizes_offered(sim.up, up)
    _run(sim, START + 10)
    for i in range(10):
        sim.flight.send(b"report %d" % i + b"." * 40, stream=1)
    _run(sim, START + 20.05)
    for i in range(10):  # pending when the outage starts: one round each goes into it, then probes
        sim.flight.send(b"report %d" % (10 + i) + b"." * 40, stream=1)
    sim.run_until(lambda: sim.flight.pending() == 0, 400)
    assert sim.flight.pending() == 0 and len(sim.received["g"]) == 20
    into_outage = [size for _, size, fate in down if fate == "outage"]
    probe_size = sim.flight.counters.probe_bytes / sim.flight.counters.probes  # sealed, all alike
    assert len([size for size in into_outage if size > probe_size]) == 10  # one round, none after
    assert sim.flight.stats()["retransmissions"] == 10
    rtt = sim.profile.rtt_s
    flight_probes = [size for size in into_outage if size == probe_size]
    ground_probes = [size for _, size, fate in up if fate == "outage"]  # the ground has nothing else to send
    assert 300 / (5 * rtt) < len(flight_probes) <= 300 / (4 * rtt) + 2  # the flight: every 4 RTTs
    assert 300 / (0.5 * rtt) < len(ground_probes) <= 300 / (0.4 * rtt) + 2  # the ground leads: under half an RTT apart
    assert sim.ground.stats()["outages"] == 1  # found by its keepalive


def test_a_big_message_goes_once_per_contact_then_on_ack_timeout(tmp_path):
    sim = _sim(tmp_path, loss=0.3, outage=(20.0, 300.0), seed=2)
    log: list[tuple[float, int, str]] = []
    _sizes_offered(sim.down, log)
    _run(sim, START + 19.9)
    sim.flight.send(b"report" * 10, stream=1)  # its round is lost to the outage: the flight sees it
    _run(sim, START + 40)
    assert sim.flight.stats()["in_outage"]
    sim.flight.send(b"j" * 16384, stream=2)  # the help's snapshot, made in the outage
    sim.run_until(lambda: sim.flight.pending() == 0, 400)
    assert sim.flight.pending() == 0
    big = [(t, fate) for t, size, fate in log if size > BIG_BUNDLE_BYTES]
    assert big and all(t >= START + 320 for t, _ in big)  # nothing into the outage
    row = sim.flight.store.conn.execute("SELECT tx FROM outbox WHERE stream=2").fetchone()
    assert len(big) == row[0]  # one copy per round, though small bundles get copies_for(0.3) = 4
    gaps = [b[0] - a[0] for a, b in zip(big, big[1:])]
    assert all(g >= sim.profile.rtt_s for g in gaps)  # again only when its ack is overdue
    assert [d.payload for d in sim.received["g"]][-1] == b"j" * 16384


@pytest.mark.parametrize("extra_s", [0.0, 0.4, 0.8, 1.2])
def test_delivery_resumes_within_about_one_rtt_of_the_outage_end(tmp_path, extra_s):
    """Asymmetric (2 s up, 1.28 s down); the ground has nothing to send and the flight's
    message is made inside the outage: the ground's keepalive finds the outage and its
    probes bring the flight the news of the link's return."""
    duration = 300.0 + extra_s
    sim = _sim(tmp_path, outage=(60.0, duration), up=2.0, down=1.28)
    up: list[tuple[float, int, str]] = []
    _sizes_offered(sim.up, up)
    sim.ground.send(b"command")
    _run(sim, START + 65)
    sim.flight.send(b"help" * 100, stream=2)
    end = START + 60 + duration
    sim.run_until(lambda: len(sim.received["g"]) == 1, end + 60 - sim.clock.now())
    (help_,) = sim.received["g"]
    assert (help_.received_at - end) / sim.profile.rtt_s <= 1.5
    probe = min(t for t, size, fate in up if fate == "accepted" and t >= end)  # the first through
    assert help_.received_at == pytest.approx(probe + 2.0 + 1.28, abs=0.1)  # the flight sent it at once
    assert sim.ground.stats()["outages"] == 1 and sim.flight.stats()["outages"] == 1
    tx = sim.flight.store.conn.execute("SELECT tx FROM outbox WHERE stream=2").fetchone()[0]
    assert tx == 2  # once before the outage was known, once at the contact


def test_a_contact_plan_is_honoured(tmp_path):
    plan = ContactPlan((PlannedGap(START + 20, 60.0),))
    sim = _sim(tmp_path, plan=plan)
    offers: list[tuple[float, int, str]] = []
    _sizes_offered(sim.up, offers)
    _sizes_offered(sim.down, offers)
    _run(sim, START + 19.0)
    sim.ground.send(b"before the gap")  # its ack would come back inside the gap
    _run(sim, START + 40)  # the flight has heard nothing for 4 RTTs: a keepalive would be due
    sim.ground.send(b"inside the gap")
    sim.flight.send(b"report inside the gap")
    sim.run_until(lambda: sim.ground.pending() == 0 and sim.flight.pending() == 0, 200)
    assert not [o for o in offers if START + 20 <= o[0] < START + 80]  # nothing, not even a probe
    assert all(fate == "accepted" for _, _, fate in offers)
    assert [d.payload for d in sim.received["f"]] == [b"before the gap", b"inside the gap"]
    inside = sim.received["f"][1]
    assert inside.received_at == pytest.approx(START + 80 + 1.28, abs=0.05)  # out as the gap ends
    assert sim.ground.stats()["retransmissions"] == 0 and sim.flight.stats()["retransmissions"] == 0
    assert sim.ground.stats()["outages"] == 0 and sim.ground.stats()["probes"] == 0


def test_the_emulator_cuts_the_link_in_a_planned_gap():
    clock = ManualClock(0.0)
    channel = Channel(direction(1.0), clock, "s", contact_plan=ContactPlan((PlannedGap(10.0, 5.0, every_s=60.0),)))
    fates = {}
    for t in (9.9, 10.0, 14.9, 15.0, 70.0, 76.0):
        clock.advance(t - clock.now())
        fates[t] = channel.offer(b"x")
    assert fates == {9.9: "accepted", 10.0: "outage", 14.9: "outage", 15.0: "accepted", 70.0: "outage",
                     76.0: "accepted"}


def test_contact_plan_lookup():
    plan = ContactPlan((PlannedGap(10.0, 5.0), PlannedGap(15.0, 5.0), PlannedGap(100.0, 10.0, every_s=60.0)))
    assert [plan.gap_end(t) for t in (9.9, 10.0, 17.0, 20.0, 105.0, 165.0, 170.0)] == [
        None, 20.0, 20.0, None, 110.0, 170.0, None]
    assert plan.stretch(0.0, 12.0) == 22.0  # 10 s of the 10-20 gap do not count
    assert plan.stretch(95.0, 130.0) == 140.0
    assert plan.stretch(95.0, 200.0) == 220.0  # two occurrences of the periodic gap
    assert ContactPlan().stretch(0.0, 5.0) == 5.0 and not ContactPlan()


@pytest.mark.parametrize("delay", [0.0, 1.28])
def test_a_quiet_link_costs_a_few_keepalives(tmp_path, delay):
    sim = _sim(tmp_path, up=delay, down=delay)
    sim.ground.send(b"command")
    sim.flight.send(b"report")
    for _ in range(20_000):  # a bounded loop: a keepalive storm at zero delay would not advance the clock
        if sim.clock.now() >= START + 600:
            break
        if not sim.step(until=START + 600):
            sim.clock.advance(0.01)
    assert sim.clock.now() >= START + 600
    assert len(sim.received["f"]) == len(sim.received["g"]) == 1
    assert 1 <= sim.ground.stats()["probes"] <= 20, sim.ground.stats()  # the ground's, slowing as the quiet lasts
    assert sim.flight.stats()["probes"] == 0  # the flight answers them
    assert sim.ground.stats()["outages"] == sim.flight.stats()["outages"] == 0


def test_the_emulator_bridge_cuts_its_channels_in_the_profiles_planned_gaps(tmp_path):
    from link_emulator.bridge import LinkBridge
    from shared.link_profile import load_profile

    path = tmp_path / "planned.yaml"
    path.write_text("defaults: {delay_s: 1.0}\ncontact_plan: [{start_s: 50, duration_s: 10}]\n")
    bridge = LinkBridge(load_profile(path), ManualClock(0.0), seed=1, ground_connect=[], flight_connect=[],
                        log_dir=tmp_path)
    for channel in bridge.channels.values():
        assert channel.offer(b"x", now=55.0) == "outage" and channel.offer(b"x", now=61.0) == "accepted"
