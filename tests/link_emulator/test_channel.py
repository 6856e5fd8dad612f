"""The channel model's statistics, queueing, outages and determinism (ManualClock, in-process)."""

import statistics

import pytest

from link_emulator.channel import Channel
from shared.clock import ManualClock
from shared.link_profile import DirectionProfile, Jitter, Loss, Outage, load_profile


def make(profile: DirectionProfile, seed=1, clock=None) -> tuple[Channel, ManualClock]:
    clock = clock or ManualClock(1000.0)
    return Channel(profile, clock, seed), clock


def drain(channel: Channel, clock: ManualClock) -> list[tuple[float, bytes]]:
    """Deliver everything still in flight; (arrival time, payload) in arrival order."""
    out = []
    while (t := channel.next_due_time()) is not None:
        clock.advance(max(0.0, t - clock.now()))
        out.extend((clock.now(), p) for p in channel.due())
    return out


def loss_runs(fates: list[str]) -> list[int]:
    runs, current = [], 0
    for fate in fates:
        if fate == "loss":
            current += 1
        elif current:
            runs.append(current)
            current = 0
    return runs + ([current] if current else [])


def test_fixed_delay_and_counters():
    channel, clock = make(DirectionProfile(delay_s=10.0))
    assert channel.offer(b"hello") == "accepted"
    clock.advance(9.999)
    assert channel.due() == []
    assert channel.next_due_time() == pytest.approx(1010.0)
    clock.advance(0.001)
    assert channel.due() == [b"hello"]
    snap = channel.snapshot()
    assert (snap["sent"], snap["bytes_sent"], snap["delivered"], snap["bytes_delivered"]) == (1, 5, 1, 5)
    assert snap["dropped"] == 0 and snap["queued"] == 0


def test_minutes_of_delay():
    channel, clock = make(load_profile("mars-far").up)
    channel.offer(b"x" * 100)
    [(t, _)] = drain(channel, clock)
    assert 1000.0 + 1338.0 - 0.06 < t < 1000.0 + 1338.0 + 0.06


def test_independent_loss_rate():
    channel, _ = make(DirectionProfile(loss=Loss(p=0.3)))
    n = 20000
    fates = [channel.offer(b"m") for _ in range(n)]
    rate = fates.count("loss") / n
    assert rate == pytest.approx(0.3, abs=0.015)
    assert channel.counters.dropped_loss == fates.count("loss")
    assert channel.counters.bytes_dropped == fates.count("loss")
    assert statistics.mean(loss_runs(fates)) == pytest.approx(1 / 0.7, abs=0.1)


def test_gilbert_elliott_is_bursty():
    spec = Loss(model="gilbert_elliott", p_good_to_bad=0.05, p_bad_to_good=0.2,
                loss_in_good=0.0, loss_in_bad=1.0)
    channel, _ = make(DirectionProfile(loss=spec))
    fates = [channel.offer(b"m") for _ in range(50000)]
    assert fates.count("loss") / len(fates) == pytest.approx(spec.nominal, abs=0.02)  # 0.2
    assert statistics.mean(loss_runs(fates)) == pytest.approx(1 / 0.2, abs=0.5)  # 5 messages


def test_disrupted_profile_averages_30_percent_in_bursts():
    channel, _ = make(load_profile("disrupted").up, clock=ManualClock(0.0))
    fates = [channel.offer(b"m", now=10.0) for _ in range(50000)]  # before the first outage
    assert fates.count("loss") / len(fates) == pytest.approx(0.30, abs=0.03)
    assert statistics.mean(loss_runs(fates)) > 3.0  # independent 30 % would give 1.43


def test_duplication():
    channel, clock = make(DirectionProfile(duplicate_p=0.1))
    n = 20000
    for i in range(n):
        channel.offer(i.to_bytes(4, "big"))
    delivered = [p for _, p in drain(channel, clock)]
    dups = channel.counters.duplicated
    assert dups / n == pytest.approx(0.1, abs=0.01)
    assert len(delivered) == n + dups == channel.counters.delivered
    assert len(set(delivered)) == n


def test_reordering_and_fifo_under_jitter():
    spacing = 0.01
    for reorder_p in (0.0, 0.1):
        profile = DirectionProfile(delay_s=1.0, jitter=Jitter("normal", 0.2), reorder_p=reorder_p,
                                   reorder_delay_s=0.5)
        channel, clock = make(profile)
        n = 5000
        for i in range(n):
            channel.offer(i.to_bytes(4, "big"), now=1000.0 + i * spacing)
        order = [int.from_bytes(p, "big") for _, p in drain(channel, clock)]
        assert sorted(order) == list(range(n))
        # a message is "overtaken" if some later message arrived before it
        late, seen_max = set(), -1
        for k in order:
            if k < seen_max:
                late.add(k)
            seen_max = max(seen_max, k)
        overtaken = len(late)
        if reorder_p == 0.0:
            assert order == list(range(n))  # jitter alone never reorders
        else:
            assert channel.counters.reordered / n == pytest.approx(0.1, abs=0.015)
            assert overtaken == pytest.approx(channel.counters.reordered, rel=0.1)


def test_jitter_distributions_and_no_negative_delay():
    for dist, scale, mean in (("uniform", 0.5, 1.0), ("normal", 0.5, 1.0),
                              ("exponential", 0.5, 1.5), ("lognormal", 0.5, None)):
        channel, clock = make(DirectionProfile(delay_s=1.0, jitter=Jitter(dist, scale)))
        # one message at a time so FIFO does not shape the sample
        delays = []
        for _ in range(4000):
            t0 = clock.now()
            channel.offer(b"m")
            [(t, _)] = drain(channel, clock)
            delays.append(t - t0)
        expected = mean if mean is not None else channel.profile.nominal_delay_s
        assert statistics.mean(delays) == pytest.approx(expected, abs=0.05)
        assert min(delays) >= 0.0
    channel, clock = make(DirectionProfile(delay_s=0.0, jitter=Jitter("normal", 1.0)))
    for _ in range(200):
        t0 = clock.now()
        channel.offer(b"m")
        [(t, _)] = drain(channel, clock)
        assert t >= t0


def test_bandwidth_serialization_and_queue_full():
    # 8000 bit/s: a 100-byte message takes 0.1 s on the air; the queue holds 500 bytes
    profile = DirectionProfile(delay_s=1.0, bandwidth_bps=8000, queue_bytes=500)
    channel, clock = make(profile)
    fates = [channel.offer(bytes(100)) for _ in range(8)]
    assert fates == ["accepted"] * 5 + ["queue_full"] * 3
    snap = channel.snapshot()
    assert (snap["dropped_queue_full"], snap["bytes_dropped_queue_full"]) == (3, 300)
    clock.advance(0.25)  # two messages have left the queue
    assert [channel.offer(bytes(100)) for _ in range(3)] == ["accepted", "accepted", "queue_full"]
    arrivals = [t - 1000.0 for t, _ in drain(channel, clock)]
    assert arrivals == pytest.approx([1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7])


def test_outage_drops_everything_inside_the_window():
    profile = DirectionProfile(delay_s=2.0, outages=(Outage(10.0, 5.0), Outage(30.0, 1.0)))
    clock = ManualClock(500.0)
    channel = Channel(profile, clock, 7)  # windows are relative to the channel's start
    fates = {}
    for i in range(400):
        t = 500.0 + i * 0.1
        fates[round(t - 500.0, 1)] = channel.offer(b"m", now=t)
        assert channel.in_outage(t) == (10.0 <= t - 500.0 < 15.0 or 30.0 <= t - 500.0 < 31.0)
    inside = [f for t, f in fates.items() if 10.0 <= t < 15.0 or 30.0 <= t < 31.0]
    outside = [f for t, f in fates.items() if not (10.0 <= t < 15.0 or 30.0 <= t < 31.0)]
    assert inside and set(inside) == {"outage"}
    assert set(outside) == {"accepted"}
    assert channel.counters.dropped_outage == len(inside) == 60
    assert len(drain(channel, clock)) == len(outside)


def test_deterministic_from_seed():
    profile = DirectionProfile(delay_s=1.0, jitter=Jitter("exponential", 0.3), loss=Loss(p=0.2),
                               duplicate_p=0.05, reorder_p=0.05, bandwidth_bps=1e5)

    def run(seed):
        channel, clock = make(profile, seed=seed)
        fates = [channel.offer(i.to_bytes(4, "big"), now=1000.0 + i * 0.01) for i in range(2000)]
        return fates, drain(channel, clock)

    assert run(42) == run(42)
    assert run(42) != run(43)


def test_outages_placed_later_count_from_their_origin_and_only_once():
    profile = DirectionProfile(delay_s=2.0, outages=(Outage(10.0, 5.0),))
    clock = ManualClock(500.0)
    channel = Channel(profile, clock, 7, place_outages=False)
    assert channel.offer(b"m", now=512.0) == "accepted"  # no window before it is placed
    assert channel.outage_origin is None and not channel.in_outage(512.0)
    channel.place_outages(600.0)  # e.g. the first message going up
    assert channel.outage_origin == 600.0
    assert [channel.offer(b"m", now=t) for t in (609.9, 610.0, 614.9, 615.0)] == [
        "accepted", "outage", "outage", "accepted"]
    with pytest.raises(RuntimeError, match="already placed"):
        channel.place_outages(700.0)
