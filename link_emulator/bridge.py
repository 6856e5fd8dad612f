"""The store-and-forward bridge between the ground and the flight Zenoh networks.

One Zenoh session per network. Subscriber callbacks only stamp each sample with the mission
time and put it on a queue (never block in a Zenoh callback); one scheduler thread offers
the samples to the direction's :class:`Channel`, releases payloads at their due mission time,
and publishes the counters on the ground network about once a wall second (also appended to
``<log-dir>/link-counters.jsonl``). The clock may be an accelerated SharedClock whose rate
changes at any time, so the scheduler never waits longer than a short poll.

Counters message (msgpack map on ``r2/link/counters``; the same dict as one JSON line in the
log): ``profile``, ``seed``, ``mission_time``, ``elapsed_s`` (mission s since the emulator
started), ``outage_origin`` (mission time the outage windows count from: the start, or the
first uplink message with ``outages_from: first_uplink``; None before that), ``wall_time`` (for logs), ``final`` (True on the last
line at shutdown), and ``up``/``down`` maps with ``sent``, ``bytes_sent``, ``delivered``,
``bytes_delivered``, ``dropped``, ``bytes_dropped``, ``dropped_{loss,outage,queue_full}`` and
their ``bytes_dropped_*``, ``duplicated``, ``reordered``, ``queued``/``bytes_queued`` (in the
link now) and ``in_outage``. "Delivered" means released onto the far network; if no one is
subscribed there at that moment the payload is gone, as on a real link.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import msgpack
import zenoh

from link_emulator.channel import Channel
from shared import keys
from shared.bus import session_config
from shared.clock import Clock
from shared.link_profile import LinkProfile
from shared.tls import Identity

log = logging.getLogger("link_emulator")

COUNTERS_FILE = "link-counters.jsonl"
_POLL_WALL_S = 0.002  # longest scheduler wait: bounds lateness after a clock-rate change (2 ms = 2.7 s at x1338)


class LinkBridge:
    """Forwards ``r2/up/bundle`` ground->flight and ``r2/down/bundle`` flight->ground."""

    def __init__(
        self,
        profile: LinkProfile,
        clock: Clock,
        *,
        seed: int,
        ground_connect: Sequence[str],
        flight_connect: Sequence[str],
        log_dir: Path,
        counters_period_s: float = 1.0,
        tls: Identity | None = None,
    ) -> None:
        self.profile = profile
        self.clock = clock
        self.seed = seed
        self.start_time = clock.now()
        at_start = profile.outages_from == "start"  # else placed when the first message goes up
        self.channels = {
            d: Channel(profile.direction(d), clock, f"{seed}:{d}", start=self.start_time, place_outages=at_start,
                       contact_plan=profile.contact_plan)
            for d in ("up", "down")
        }
        self._connect = {"ground": list(ground_connect), "flight": list(flight_connect)}
        self._tls = tls  # the bridge's certificate on tls/ links (each router lets only it touch the link keys)
        self._counters_path = Path(log_dir) / COUNTERS_FILE
        self._period = counters_period_s
        self._inbox: queue.SimpleQueue[tuple[str, float, bytes]] = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sessions: dict[str, zenoh.Session] = {}
        self._keep: list[Any] = []  # subscribers and publishers live as long as the bridge

    # -- life cycle ------------------------------------------------------------------------

    def start(self) -> None:
        for network in ("ground", "flight"):
            config = session_config(connect=self._connect[network], tls=self._tls)
            config.insert_json5("listen/endpoints", "[]")  # the emulator only connects
            self._sessions[network] = zenoh.open(config)
        ground, flight = self._sessions["ground"], self._sessions["flight"]
        reliable = dict(
            congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE
        )
        self._out = {
            "up": flight.declare_publisher(keys.UPLINK, **reliable),
            "down": ground.declare_publisher(keys.DOWNLINK, **reliable),
        }
        self._counters_pub = ground.declare_publisher(keys.LINK_COUNTERS)
        self._keep += [
            ground.declare_subscriber(keys.UPLINK, self._receiver("up")),
            flight.declare_subscriber(keys.DOWNLINK, self._receiver("down")),
            *self._out.values(),
            self._counters_pub,
        ]
        self._thread = threading.Thread(target=self._run, name="link-scheduler", daemon=True)
        self._thread.start()

    def stop(self) -> dict[str, Any]:
        """Stop the scheduler, write and publish the final counters, close the sessions."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        final = self._publish_counters(final=True)
        for session in self._sessions.values():
            session.close()
        return final

    # -- threads ---------------------------------------------------------------------------

    def _receiver(self, direction: str):
        def on_sample(sample: zenoh.Sample) -> None:
            self._inbox.put((direction, self.clock.now(), sample.payload.to_bytes()))

        return on_sample

    def _run(self) -> None:
        self._publish_counters(final=False)  # a first line at once: the bridge is up
        next_publish = time.monotonic() + self._period
        while not self._stop.is_set():
            self._release_due()
            if time.monotonic() >= next_publish:
                self._publish_counters(final=False)
                next_publish += self._period
            try:
                direction, t, payload = self._inbox.get(timeout=self._wait_wall_s(next_publish))
            except queue.Empty:
                continue
            self._offer(direction, t, payload)
            self._drain_inbox()

    def _drain_inbox(self) -> None:
        while True:
            try:
                direction, t, payload = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._offer(direction, t, payload)

    def _offer(self, direction: str, t: float, payload: bytes) -> None:
        if direction == "up" and self.channels["up"].outage_origin is None:
            for channel in self.channels.values():  # outages_from: first_uplink
                channel.place_outages(t)
            log.info("outage windows placed from the first uplink message at mission time %.3f", t)
        self.channels[direction].offer(payload, now=t)

    def _release_due(self) -> None:
        now = self.clock.now()
        for direction, channel in self.channels.items():
            for payload in channel.due(now):
                self._out[direction].put(payload)

    def _wait_wall_s(self, next_publish: float) -> float:
        wait = min(_POLL_WALL_S, max(0.0, next_publish - time.monotonic()))
        dues = [t for c in self.channels.values() if (t := c.next_due_time()) is not None]
        if dues:
            wait = min(wait, self.clock.wall_timeout(max(0.0, min(dues) - self.clock.now())))
        return wait

    # -- counters --------------------------------------------------------------------------

    def counters(self, *, final: bool = False) -> dict[str, Any]:
        now = self.clock.now()
        return {
            "profile": self.profile.name,
            "seed": self.seed,
            "mission_time": now,
            "elapsed_s": now - self.start_time,
            "outage_origin": self.channels["up"].outage_origin,  # None until placed
            "wall_time": time.time(),  # for reading logs only, never mission time
            "final": final,
            "up": self.channels["up"].snapshot(now),
            "down": self.channels["down"].snapshot(now),
        }

    def _publish_counters(self, *, final: bool) -> dict[str, Any]:
        data = self.counters(final=final)
        try:
            self._counters_pub.put(msgpack.packb(data, use_bin_type=True))
        except zenoh.ZError as exc:  # a closing session must not lose the log line
            log.warning("could not publish counters: %s", exc)
        with self._counters_path.open("a") as f:
            f.write(json.dumps(data) + "\n")
        return data
