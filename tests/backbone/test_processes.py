"""The three real processes: ping over mars-far on the accelerated clock, nothing crosses
without the emulator (nor through another process holding a certificate of the mission's CA, nor
from a client in clear: each network is a TLS router with access control), and SIGKILL of either
end mid-stream loses and duplicates nothing, while a listener in the link's own place on both
networks (the bridge's certificate: what a receiver in view of the antenna hears) reads nothing."""

from __future__ import annotations

import json
import sqlite3
import time
from collections import Counter

import pytest
import zenoh

from ground.console import Console
from scenarios.run import Stack
from shared import keys as kx
from shared.auth import generate_key
from shared.bus import session_config
from shared.link_profile import load_profile
from shared.tls import BRIDGE, issue, load_identity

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


def _client(endpoint: str, identity=None, timeout_ms: int = 5000) -> zenoh.Session:
    config = session_config(connect=[endpoint], tls=identity)
    config.insert_json5("mode", '"client"')
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/timeout_ms", str(timeout_ms))
    return zenoh.open(config)


def _received(db, key: str) -> int:
    """Every bundle copy a side's delivery endpoint has taken in, well-formed or not (its status
    in its database, rewritten every half second)."""
    conn = sqlite3.connect(db)
    try:
        stats = json.loads(conn.execute("SELECT value FROM kv WHERE key=?", (key,)).fetchone()[0])
    finally:
        conn.close()
    return stats["received_copies"] + sum(v for k, v in stats.items() if k.startswith("refused_"))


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
        with pytest.raises(zenoh.ZError):  # a client in clear cannot even join
            _client(f"tcp/127.0.0.1:{stack.flight_port}", timeout_ms=300).close()
        intruder = issue(stack.tls_dir, "intruder", "r2-intruder")  # the mission's CA, not the bridge's name
        overheard: list[bytes] = []
        subscribers = []  # kept: a subscriber dropped is undeclared
        sessions = [_client(f"tls/127.0.0.1:{port}", intruder) for port in (stack.ground_port, stack.flight_port)]
        try:
            for session in sessions:
                for key in (kx.UPLINK, kx.DOWNLINK, kx.LINK_COUNTERS):
                    assert not session.declare_publisher(key).matching_status.matching  # no one to tell
                    session.put(key, b"forged")
                subscribers += [session.declare_subscriber(k, lambda s: overheard.append(s.payload.to_bytes()))
                                for k in (kx.UPLINK, kx.DOWNLINK)]
            time.sleep(2.0)  # many retransmission timeouts on a link with no delay
            assert overheard == []  # the ground sent its ping again and again: nobody else heard it
        finally:
            for session in sessions:
                session.close()
        assert _received(run / "flight.db", "flight") == 0  # the forgeries went nowhere
        assert _received(run / "ground.db", "delivery") == 0
        assert console.command(cid).status == "queued"
        assert console.downlink() == []
        flight = sqlite3.connect(run / "flight.db")
        assert flight.execute("SELECT COUNT(*) FROM rx_cum").fetchone()[0] == 0
        assert flight.execute("SELECT COUNT(*) FROM outbox").fetchone()[0] == 0
        flight.close()
        stack.start_link()  # the bridge appears: the queued command goes through
        assert console.wait(cid, wall_timeout=20).status == "accepted"
        assert stack.transport() == {"tls": True, "access_control": True, "routers": 2}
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
        bridge = load_identity(stack.tls_dir, BRIDGE)
        listeners = [_client(f"tls/127.0.0.1:{port}", bridge) for port in (stack.ground_port, stack.flight_port)]
        subs = [s.declare_subscriber(key, lambda sample: heard.append(sample.payload.to_bytes()))
                for s, key in zip(listeners, (kx.UPLINK, kx.DOWNLINK))]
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
