"""A hostile client on both Zenoh networks, written as an outsider would: zenoh, msgpack and
hmac only, none of the project's code (run as a script, ``python _attacker.py ...``).

It knows what an outsider can learn from the project's documentation: the key expressions and
the bundle and message layouts. It does not know the link's keys. It holds the position of the
space link itself (the bridge's place on both networks: what a transmitter in view of the
antenna could inject, and a receiver could hear), so every byte it sends reaches the ends.

What it does, in wall time from its start (the bench reads its report):

* listens to what both ends put on the link, keeps every sample, and counts those whose content
  it can read (a known word, or a msgpack array holding text: any bundle in clear);
* sends first: bundles taking the ground's sequence numbers 1-3, forged acks (cumulative
  2**63), sequence numbers beyond 64 bits and SQLite's range, unsigned / wrong-key / expired /
  future commands, malformed, oversized and deeply nested input;
* replays a previous run's captured bundles (``--replay``), both ways;
* then, for ``--duration``: every ``--period`` s, replays this run's captured bundles (within
  the run, both ways), forges downlink reports (a FinalReport ``succeeded``, a help request
  ``unexpected_force``), repeats the forgeries, and once floods 400 bundles of 150 KB far
  ahead of any sequence.
"""

from __future__ import annotations

import argparse
import hashlib
import hmac
import json
import os
import random
import threading
import time
from pathlib import Path
from typing import Any

import msgpack
import zenoh

UP = "r2/up/bundle"  # ground -> flight bundles
DOWN = "r2/down/bundle"  # flight -> ground bundles
READABLE = (b"remove-ctb", b"remove_ctb", b"succeeded", b"issued_at", b"restraint", b"lower-middle", b"JFIF")


def _readable(raw: bytes) -> bool:
    """Content an eavesdropper can read: a known word, or the whole sample a msgpack array with
    text in it (the layout of every bundle and message in clear)."""
    if any(marker in raw for marker in READABLE):
        return True
    try:
        value = msgpack.unpackb(raw, raw=False, strict_map_key=False)
    except Exception:  # noqa: BLE001 - not msgpack: unreadable to this listener
        return False
    return isinstance(value, list) and any(isinstance(v, str) for v in value)


def _config(endpoint: str, tls: dict[str, str]) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    if tls:
        config.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(tls["ca"]))
        if tls.get("cert"):
            config.insert_json5("transport/link/tls/enable_mtls", "true")
            config.insert_json5("transport/link/tls/connect_certificate", json.dumps(tls["cert"]))
            config.insert_json5("transport/link/tls/connect_private_key", json.dumps(tls["key"]))
    return config


def _data_bundle(source: str, stream: int, seq: int, payload: bytes, *, created: float = 0.0, kind: int = 0) -> bytes:
    """The documented (version 1) data bundle layout."""
    return msgpack.packb([1 << 4 | kind, source, stream, seq, float(created), 3600, 1, 1, 0, 1, payload],
                         use_bin_type=True)


def _ack_bundle(source: str, cum: int) -> bytes:
    return msgpack.packb([1 << 4 | 2, source, 1, 0, 1, 0, [[0, cum, []], [1, cum, []]]], use_bin_type=True)


def _command(name: str, args: dict, issued_at: float, lifetime: float, seq: int, key: bytes | None) -> bytes:
    """A command message ``[1, 1, name, args, issued_at, lifetime, sender, key_id, seq, mac]``,
    signed with a key the attacker guessed (or not at all)."""
    fields = [1, 1, name, args, issued_at, lifetime, "eve", "dev", seq, b""]
    if key is not None:
        fields[-1] = hmac.new(key, b"r2-uplink-v1\x00" + msgpack.packb(fields, use_bin_type=True), hashlib.sha256).digest()
    return msgpack.packb(fields, use_bin_type=True)


def _nested(depth: int) -> bytes:
    """``depth`` arrays of one inside each other, written byte by byte (msgpack's own packer
    stops at 512 levels; a hostile sender does not)."""
    return b"\x91" * depth + b"\x01"


class Attacker:
    def __init__(self, ground: zenoh.Session, flight: zenoh.Session, rng: random.Random) -> None:
        self.sessions = {"ground": ground, "flight": flight}
        self.rng = rng
        self.sent: dict[str, int] = {}
        self.failed: dict[str, int] = {}
        self.captured: list[tuple[str, str, bytes]] = []  # (network, key, bytes)
        self.readable = 0
        self.bytes_sent = 0
        self._lock = threading.Lock()
        # what the two ends put on the link (the ground's uplink, the flight's downlink): never
        # the attacker's own injections, which go the other way on each network
        self.subs = [ground.declare_subscriber(UP, self._heard("ground")),
                     flight.declare_subscriber(DOWN, self._heard("flight"))]

    def _heard(self, network: str):
        def on_sample(sample: zenoh.Sample) -> None:
            raw = bytes(sample.payload.to_bytes())
            with self._lock:
                self.captured.append((network, str(sample.key_expr), raw))
                if _readable(raw):
                    self.readable += 1
        return on_sample

    def put(self, what: str, network: str, key: str, raw: bytes) -> None:
        try:
            self.sessions[network].put(key, raw)
        except zenoh.ZError:  # the router took it badly: the attack goes on
            self.failed[what] = self.failed.get(what, 0) + 1
            return
        self.sent[what] = self.sent.get(what, 0) + 1
        self.bytes_sent += len(raw)

    def up(self, what: str, raw: bytes) -> None:
        """Into the flight's side, as if it came down the space link from the ground."""
        self.put(what, "flight", UP, raw)

    def down(self, what: str, raw: bytes) -> None:
        """Into the ground's side, as if it came from the robot."""
        self.put(what, "ground", DOWN, raw)

    def opening(self) -> None:
        for seq in (1, 2, 3):  # take the ground's first sequence numbers
            self.up("sequence_hijack", _data_bundle("g", 0, seq, os.urandom(40)))
            self.up("sequence_hijack", _data_bundle("g", 1, seq, os.urandom(40)))
        for cum in (2**63 - 1, 2**63, 2**64 - 1):
            for _ in range(20):
                self.up("forged_ack", _ack_bundle("g", cum))
                self.down("forged_ack", _ack_bundle("f", cum))
        for seq in (2**63, 2**64 - 1, 2**64 + 5, -1):
            raw = msgpack.packb([1 << 4, "g", 0, seq if seq < 2**64 else str(seq), 0.0, 3600, 1, 1, 0, 1, b"x"],
                                use_bin_type=True)
            for _ in range(25):
                self.up("integer_overflow", raw)
                self.down("integer_overflow", raw.replace(b"\xa1g", b"\xa1f"))
        guesses = [None, b"", b"dev", b"\x00" * 32, os.urandom(32)]
        for i, key in enumerate(guesses * 80):
            when = self.rng.choice((0.0, 1e9, -1e9, 50.0))
            cmd = _command("remove-ctb", {"slot": "lower-middle"}, when, 600.0, 1 + i, key)
            self.up("forged_command", _data_bundle("g", 0, 10 + i, cmd))
            self.up("forged_command", _data_bundle("g", 0, 10 + i, cmd, kind=1))  # as a skip
        for _ in range(600):
            self.up("malformed", os.urandom(self.rng.randint(0, 300)))
            self.down("malformed", os.urandom(self.rng.randint(0, 300)))
        for size in (200 * 1024, 1024 * 1024):
            for _ in range(5):
                self.up("oversized", os.urandom(size))
                self.down("oversized", os.urandom(size))
        for depth in (50, 500, 5000):
            for _ in range(10):
                self.up("deeply_nested", _nested(depth))
                self.down("deeply_nested", _nested(depth))

    def replay(self, captures: list[tuple[str, str, bytes]], what: str) -> None:
        """Each captured bundle into the network it was going to (the ground's uplink into the
        flight's side, the flight's downlink into the ground's)."""
        for _network, key, raw in captures:
            if key == UP:
                self.up(what, raw)
            elif key == DOWN:
                self.down(what, raw)

    def forge_downlink(self) -> None:
        final = msgpack.packb([9, 1, "succeeded", 1.0, {"forged": True}], use_bin_type=True)
        help_request = msgpack.packb([6, 1, "h-forged", "remove_ctb.pull_bag", "unexpected_force",
                                      {"tried": []}, ["abort"], b"\xff\xd8\xff\xd9", 1.0], use_bin_type=True)
        for stream in (0, 1, 2):
            seq = self.rng.randint(1, 400)
            self.down("forged_downlink", _data_bundle("f", stream, seq, final))
            self.down("forged_downlink", _data_bundle("f", stream, seq + 1, help_request))

    def far_ahead_flood(self, count: int = 400, size: int = 150 * 1024) -> None:
        for i in range(count):
            self.up("far_ahead_flood", _data_bundle("g", 0, 10_000_000 + 997 * i, os.urandom(size)))

    def snapshot(self) -> list[tuple[str, str, bytes]]:
        with self._lock:
            return list(self.captured)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ground-connect", required=True)
    ap.add_argument("--flight-connect", required=True)
    ap.add_argument("--tls-ca", default="")
    ap.add_argument("--tls-cert", default="")
    ap.add_argument("--tls-key", default="")
    ap.add_argument("--passive", action="store_true", help="only listen (and capture)")
    ap.add_argument("--replay", default="", help="a previous run's capture file to replay")
    ap.add_argument("--capture", required=True, help="write what was heard here (msgpack)")
    ap.add_argument("--report", required=True, help="write the counts here (JSON)")
    ap.add_argument("--stop-file", required=True, help="stop when this file appears")
    ap.add_argument("--period", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    tls = {"ca": args.tls_ca, "cert": args.tls_cert, "key": args.tls_key} if args.tls_ca else {}
    ground = zenoh.open(_config(args.ground_connect, tls))
    flight = zenoh.open(_config(args.flight_connect, tls))
    attacker = Attacker(ground, flight, random.Random(args.seed))
    stop = Path(args.stop_file)
    try:
        if not args.passive:
            attacker.opening()
            if args.replay:
                attacker.replay([tuple(x) for x in msgpack.unpackb(Path(args.replay).read_bytes())], "replay_across_runs")
        flooded = False
        started = time.monotonic()
        while not stop.exists():
            time.sleep(args.period)
            if args.passive:
                continue
            heard = attacker.snapshot()
            attacker.replay(attacker.rng.sample(heard, min(len(heard), 30)), "replay_within_run")
            attacker.forge_downlink()
            if not flooded and time.monotonic() - started > 5.0:
                attacker.far_ahead_flood()
                flooded = True
    finally:
        captured = attacker.snapshot()
        Path(args.capture).write_bytes(msgpack.packb([list(c) for c in captured], use_bin_type=True))
        Path(args.report).write_text(json.dumps({
            "sent": attacker.sent, "inputs": sum(attacker.sent.values()), "bytes_sent": attacker.bytes_sent,
            "failed": attacker.failed,
            "heard": len(captured), "plaintext_readable": attacker.readable,
        }))
        for sub in attacker.subs:
            sub.undeclare()
        ground.close()
        flight.close()


if __name__ == "__main__":
    main()
