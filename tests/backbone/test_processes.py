"""The three real processes: ping over mars-far on the accelerated clock, nothing crosses
without the emulator, and SIGKILL of either end mid-stream loses and duplicates nothing, while
a passive listener on both Zenoh networks reads nothing of it."""

from __future__ import annotations

import sqlite3
import time
from collections import Counter

import pytest

from ground.console import Console
from scenarios.run import Stack
from shared import keys as kx
from shared.auth import generate_key
from shared.bus import open_session
from shared.link_profile import load_profile

pytestmark = pytest.mark.slow

N = 200
# A delayed, lossy, duplicating, reordering link at wall speed (RTT 0.5 s).
STRESS_PROFILE = """
description: test link for kill/restart
defaults:
  delay_s: 0.25
  jitter: {distribution: normal, scale: 0.002}
  loss: 0.1
  duplicate_p: 0.05
  reorder_p: 0.05
  reorder_delay_s: 0.05
"""


@pytest.fixture
def keys(tmp_path):
    generate_key(tmp_path / "keys", "test")
    return tmp_path / "keys"


def _wait(predicate, wall_s: float, what: str) -> None:
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.serial
def test_ping_over_mars_far_matches_the_profile_rtt(tmp_path, keys):
    # the 44.6-minute round trip over 20 s of wall time (x134): tens of milliseconds of wall-clock
    # latency on a loaded machine are then a few mission seconds, well inside the 1 % checked
    rate = load_profile("mars-far").rtt_s / 20.0
    with Stack(tmp_path / "run", "mars-far", keys_dir=keys, rate=rate) as stack:
        stack.start_all()
        console = Console(stack.run_dir, keys_dir=keys, clock=stack.clock)
        cid = console.send("ping")
        status = console.wait(cid, wall_timeout=60)
        pong = console.wait_event(cid, "pong", wall_timeout=60)
        assert status.status == "accepted" and pong is not None
        rtt = pong["received_at"] - status.first_tx
        assert stack.link.rtt_s == pytest.approx(2676.0, rel=1e-3)
        assert rtt == pytest.approx(stack.link.rtt_s, rel=0.01), rtt
        assert pong["body"]["data"]["issued_at"] == status.issued_at


def test_without_the_emulator_nothing_crosses(tmp_path, keys):
    run = tmp_path / "run"
    run.mkdir()
    with Stack(run, "local", keys_dir=keys) as stack:
        stack.start_ends()
        console = Console(run, keys_dir=keys, clock=stack.clock)
        cid = console.send("ping")
        time.sleep(2.0)  # many retransmission timeouts on a link with no delay
        assert console.command(cid).status == "queued"
        assert console.downlink() == []
        flight = sqlite3.connect(run / "flight.db")
        assert flight.execute("SELECT COUNT(*) FROM rx_cum").fetchone()[0] == 0
        assert flight.execute("SELECT COUNT(*) FROM outbox").fetchone()[0] == 0
        flight.close()
        stack.start_link()  # the bridge appears: the queued command goes through
        assert console.wait(cid, wall_timeout=20).status == "accepted"
        stack.stop("link-emulator")  # and when it goes away, nothing crosses again
        cid2 = console.send("ping")
        time.sleep(1.5)
        assert console.command(cid2).status == "queued"
        assert [r["command_id"] for r in console.downlink(kind="Ack")] == [cid]


@pytest.mark.parametrize("victim", ["flight", "ground"])
def test_sigkill_mid_stream_loses_and_duplicates_nothing(tmp_path, keys, victim):
    run = tmp_path / "run"
    run.mkdir()
    profile = tmp_path / "stress.yaml"
    profile.write_text(STRESS_PROFILE)
    with Stack(run, str(profile), keys_dir=keys, rate=1.0, seed=5) as stack:
        stack.start_all()
        heard: list[bytes] = []
        listeners = [open_session(connect=[f"tcp/127.0.0.1:{port}"]) for port in (stack.ground_port, stack.flight_port)]
        subs = [s.declare_subscriber(f"{kx.PREFIX}/*/bundle", lambda sample: heard.append(sample.payload.to_bytes()))
                for s in listeners]
        console = Console(run, keys_dir=keys, clock=stack.clock)
        ids: list[str] = []

        def answered() -> int:
            return len(console.downlink(kind="Ack"))

        for i in range(N):  # a stream of commands; the victim dies in the middle of it
            ids.append(console.send("ping", lifetime=3600))
            if i % 10 == 9:
                time.sleep(0.1)
            if i == N // 2:
                assert 0 < answered() < len(ids)  # bundles in flight both ways
                stack.kill(victim)
            if i == N // 2 + 50:
                stack.start(victim)
        _wait(lambda: len(console.downlink(kind="Event")) >= N and answered() >= N, 120, "every ack and pong")
        time.sleep(1.5)  # anything duplicated would have arrived by now
        acks = [r["command_id"] for r in console.downlink(kind="Ack")]
        pongs = [r["body"]["data"]["command"] for r in console.downlink(kind="Event")]
        assert acks == ids, Counter(acks).most_common(3)
        assert pongs == ids, Counter(pongs).most_common(3)
        assert console.downlink(kind="Rejection") == []
        assert all(console.command(i).status == "accepted" for i in ids)
        counters = stack.link_counters()
        assert counters["up"]["dropped"] > 0 and counters["up"]["duplicated"] > 0
        for sub, session in zip(subs, listeners):
            sub.undeclare()
            session.close()
        # every bundle both ways is sealed: the listener reads neither a command nor a report
        assert len(heard) > 4 * N and all(raw[:6] == b"\xa1\x04test" for raw in heard)
        assert not any(word in raw for raw in heard for word in (b"ping", b"pong", b"issued_at"))
