"""The real link-emulator process between two Zenoh networks on free loopback ports: payloads
cross with the profile's delay on an accelerated SharedClock (whose rate changes mid-flight),
counters arrive on r2/link/counters and in the log, SIGTERM exits 0 after a final line, and
with the emulator stopped nothing crosses."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import msgpack
import pytest

from shared import keys
from shared.bus import open_session
from shared.clock import SharedClock
from shared.link_profile import load_profile

ROOT = Path(__file__).resolve().parents[2]
RATE = 50.0  # mars-near's 180 s one way takes ~2 s of wall time (the rate doubles mid-flight)
# Lateness allowed for scheduling and Zenoh hops on a loaded 2-core machine (typically 1-4 ms;
# one CI run saw 66 ms). The emulator's precision is measured by `scenarios bench link`; here
# it only has to follow the rate change, which a stale deadline would miss by ~165 s.
LATE_WALL_S = 0.25


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def start_emulator(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "link_emulator", *args], cwd=ROOT, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def stop_pid(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


class Recorder:
    """Arrivals on one key, stamped with mission time (callbacks only append)."""

    def __init__(self, session, key, clock, decode=bytes):
        self.items: list[tuple[float, object]] = []
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(
            key, lambda s: self._add(clock.now(), decode(s.payload.to_bytes()))
        )

    def _add(self, t, item):
        with self._lock:
            self.items.append((t, item))

    def payloads(self):
        with self._lock:
            return [p for _, p in self.items]


@pytest.mark.slow
@pytest.mark.serial
def test_emulator_bridges_with_profile_delay_and_counters(tmp_path):
    profile = load_profile("mars-near")
    clock = SharedClock.create(tmp_path / "clock", rate=RATE, start=1000.0)
    p, q = free_port(), free_port()
    ground = open_session(listen=[f"tcp/127.0.0.1:{p}"])
    flight = open_session(listen=[f"tcp/127.0.0.1:{q}"])
    at_flight = Recorder(flight, keys.UPLINK, clock)
    at_ground = Recorder(ground, keys.DOWNLINK, clock)
    counters = Recorder(ground, keys.LINK_COUNTERS, clock, decode=msgpack.unpackb)
    proc = start_emulator([
        "--profile", "mars-near", "--ground-connect", f"tcp/127.0.0.1:{p}",
        "--flight-connect", f"tcp/127.0.0.1:{q}", "--clock", str(tmp_path / "clock"),
        "--seed", "5", "--log-dir", str(tmp_path / "logs"),
    ])
    try:
        up_pub = ground.declare_publisher(keys.UPLINK)
        down_pub = flight.declare_publisher(keys.DOWNLINK)
        wait_for(lambda: up_pub.matching_status.matching and down_pub.matching_status.matching,
                 10, "the emulator's subscribers on both networks")
        sent_at = clock.now()
        up_pub.put(b"command-1")
        down_pub.put(b"report-1")
        time.sleep(0.3)
        clock.set_rate(2 * RATE)  # the master changes the acceleration while both are in flight
        wait_for(lambda: at_flight.items and at_ground.items, 10, "both payloads to cross")
        (t_up, up), (t_down, down) = at_flight.items[0], at_ground.items[0]
        assert (up, down) == (b"command-1", b"report-1")
        # never early (beyond the profile's +-50 ms jitter), and late only by scheduling
        for measured, d in ((t_up - sent_at, profile.up), (t_down - sent_at, profile.down)):
            assert d.delay_s - d.jitter.scale - 1e-3 <= measured
            assert measured <= d.delay_s + d.jitter.scale + LATE_WALL_S * clock.rate
        # nothing crosses early, nothing crosses twice, and nothing echoes back
        time.sleep(0.2)
        assert at_flight.payloads() == [b"command-1"] and at_ground.payloads() == [b"report-1"]
        wait_for(lambda: any(c["up"]["delivered"] == 1 and c["down"]["delivered"] == 1
                             for c in counters.payloads()), 5, "counters with the deliveries")
        last = counters.payloads()[-1]
        assert last["profile"] == "mars-near" and last["seed"] == 5
        assert last["up"]["sent"] == 1 and last["up"]["bytes_sent"] == len(b"command-1")
        assert last["down"]["bytes_delivered"] == len(b"report-1")
        assert last["up"]["dropped"] == 0 and last["up"]["in_outage"] is False
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        lines = [json.loads(x) for x in (tmp_path / "logs" / "link-counters.jsonl").read_text().splitlines()]
        assert lines[-1]["final"] is True and lines[-1]["up"]["delivered"] == 1
        assert "seed 5" in proc.stderr.read()

        # with the emulator stopped, nothing crosses (not even after the profile's delay)
        wait_for(lambda: not list(flight.info.peers_zid()), 10, "the emulator to disconnect")
        clock.set_rate(8 * RATE)  # only absence is checked from here on: no need to be slow
        up_pub.put(b"command-2")
        down_pub.put(b"report-2")
        time.sleep(2 * profile.up.delay_s / clock.rate)
        assert at_flight.payloads() == [b"command-1"] and at_ground.payloads() == [b"report-1"]
        assert not list(ground.info.peers_zid()) and not list(flight.info.peers_zid())
    finally:
        stop_pid(proc)
        ground.close()
        flight.close()


def test_bad_profile_is_refused_with_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("up: {loss: 3}\n")
    proc = start_emulator(["--profile", str(bad), "--ground-connect", "tcp/127.0.0.1:1",
                           "--flight-connect", "tcp/127.0.0.1:2", "--log-dir", str(tmp_path)])
    try:
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 2
        assert str(bad) in err and "up.loss" in err
        assert not (tmp_path / "link-counters.jsonl").exists()
    finally:
        stop_pid(proc)


@pytest.mark.slow
def test_emulator_loss_statistics_and_reconnect_after_ground_restart(tmp_path):
    """1000 uplink messages over lunar-lossy lose ~30 %, the counters add up, and after the
    ground station's session dies and comes back on its port the link carries again."""
    import zenoh

    clock = SharedClock.create(tmp_path / "clock", rate=50.0)
    p, q = free_port(), free_port()
    ground = open_session(listen=[f"tcp/127.0.0.1:{p}"])
    flight = open_session(listen=[f"tcp/127.0.0.1:{q}"])
    at_flight = Recorder(flight, keys.UPLINK, clock)
    proc = start_emulator([
        "--profile", "lunar-lossy", "--ground-connect", f"tcp/127.0.0.1:{p}",
        "--flight-connect", f"tcp/127.0.0.1:{q}", "--clock", str(tmp_path / "clock"),
        "--seed", "11", "--log-dir", str(tmp_path),
    ])
    try:
        pub = ground.declare_publisher(keys.UPLINK, congestion_control=zenoh.CongestionControl.BLOCK)
        wait_for(lambda: pub.matching_status.matching, 10, "the emulator's subscriber")
        n = 1000
        for i in range(n):
            pub.put(i.to_bytes(4, "big"))
            if i % 100 == 99:
                time.sleep(0.01)
        time.sleep(0.5)  # 25 mission s: everything has arrived or been dropped
        got = [int.from_bytes(x, "big") for x in at_flight.payloads()]
        assert got == sorted(got)  # lunar-lossy neither reorders nor duplicates
        assert len(got) / n == pytest.approx(0.70, abs=0.05)

        ground.close()  # the ground station dies...
        time.sleep(0.3)
        ground = open_session(listen=[f"tcp/127.0.0.1:{p}"])  # ...and restarts on its port
        pub = ground.declare_publisher(keys.UPLINK)
        wait_for(lambda: pub.matching_status.matching, 10, "the emulator to reconnect")
        before = len(at_flight.items)
        for i in range(20):
            pub.put(b"after-restart")
        wait_for(lambda: len(at_flight.items) > before, 5, "a message after the restart")

        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        final = json.loads((tmp_path / "link-counters.jsonl").read_text().splitlines()[-1])
        up = final["up"]
        assert final["final"] and up["sent"] == n + 20
        assert up["delivered"] == len(at_flight.items)
        assert up["sent"] == up["delivered"] + up["dropped"] + up["queued"]
        assert up["dropped"] == up["dropped_loss"]
        print(f"lunar-lossy through the process: {len(got)}/{n} delivered "
              f"({1 - len(got) / n:.3f} lost)")
    finally:
        stop_pid(proc)
        ground.close()
        flight.close()


@pytest.mark.slow
@pytest.mark.serial
def test_outages_from_the_first_uplink_message_hit_the_command_at_any_clock_rate(tmp_path):
    """With ``outages_from: first_uplink`` a window at 0-20 s drops the first command (sent
    100 mission s after the emulator started, when a window from the start would be long
    over) and the flight's report going down meanwhile, and lets the next command through."""
    profile = tmp_path / "window.yaml"
    profile.write_text("outages_from: first_uplink\n"
                       "defaults: {delay_s: 1.0, outages: [{start_s: 0, duration_s: 20}]}\n")
    clock = SharedClock.create(tmp_path / "clock", rate=100.0)
    p, q = free_port(), free_port()
    ground = open_session(listen=[f"tcp/127.0.0.1:{p}"])
    flight = open_session(listen=[f"tcp/127.0.0.1:{q}"])
    at_flight = Recorder(flight, keys.UPLINK, clock)
    at_ground = Recorder(ground, keys.DOWNLINK, clock)
    proc = start_emulator([
        "--profile", str(profile), "--ground-connect", f"tcp/127.0.0.1:{p}",
        "--flight-connect", f"tcp/127.0.0.1:{q}", "--clock", str(tmp_path / "clock"),
        "--log-dir", str(tmp_path / "logs"),
    ])
    try:
        up_pub = ground.declare_publisher(keys.UPLINK)
        down_pub = flight.declare_publisher(keys.DOWNLINK)
        wait_for(lambda: up_pub.matching_status.matching and down_pub.matching_status.matching,
                 10, "the emulator's subscribers on both networks")
        started = clock.now()
        clock.sleep_until(started + 100.0)
        up_pub.put(b"command-1")  # places the window: dropped
        time.sleep(0.05)
        down_pub.put(b"report-1")  # inside the window too: dropped
        clock.sleep(25.0)  # the window is over
        up_pub.put(b"command-2")
        wait_for(lambda: at_flight.items, 5, "the second command to cross")
        assert at_flight.payloads() == [b"command-2"] and at_ground.payloads() == []
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        final = json.loads((tmp_path / "logs" / "link-counters.jsonl").read_text().splitlines()[-1])
        assert final["up"]["dropped_outage"] == 1 and final["down"]["dropped_outage"] == 1
        assert final["outage_origin"] - started >= 100.0
        assert "from the first uplink" in proc.stderr.read()
    finally:
        stop_pid(proc)
        ground.close()
        flight.close()
