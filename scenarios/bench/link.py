"""``scenarios bench link``: the delivery protocol over every shipped link profile.

Per profile, 200 signed commands go up (paced over the run, so the disrupted profile's outages
fall in the middle) and the real :class:`flight.app.FlightApp` answers each with an Ack and a
``pong`` down. Both ends are the real delivery endpoints with their SQLite stores and their
seals (every copy of every bundle authenticated and encrypted: ``seal_overhead_bytes`` is what
that adds to each, measured over every copy both ways, and it is in ``overhead_bytes``); the link is
the emulator's own channel model (delay, jitter, loss, duplication, reordering, bandwidth queue,
outages) driven in-process on an event-driven clock, so a 44-minute round trip costs no wall
time and adds no timing noise. Times are multiples of the profile's nominal RTT.

As a check of the whole chain, each profile also gets a few ``ping`` round trips through the
real processes (flight, link-emulator, ground station over Zenoh) on a SharedClock whose rate
makes one RTT last ~2 s of wall time (``ping_rtt_processes``: median measured RTT / profile RTT).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from flight.app import FlightApp
from ground.console import Console
from scenarios.bench._linksim import LinkSim
from scenarios.run import Stack
from shared.auth import generate_key, sign
from shared.codec import pack
from shared.link_profile import load_profile
from shared.protocol import Ack, Command, Event, decode, encode

PINGS_PER_PROFILE = 3
PROFILES = ("local", "iss", "lunar", "lunar-lossy", "mars-near", "mars-far", "disrupted")
N_COMMANDS = 200
COMMAND = ("run_block", {"block": "remove_ctb", "speed": 0.5})


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def bench_profile(name: str, folder: Path, seed: int = 1) -> dict[str, Any]:
    wall0 = time.monotonic()
    profile = load_profile(name)
    rtt = profile.rtt_s
    key = generate_key(folder / "keys", "bench")[0]
    sim = LinkSim(profile, folder, seed=seed)
    sim.auto_consume["f"] = False
    app = FlightApp(sim.flight, sim.clock, {key.key_id: key})
    executed: list[str] = []

    def handler(command: Command, flight: FlightApp) -> None:  # executes, then reports down
        executed.append(command.id)
        flight.send_down(Event("remove_ctb", "done", flight.clock.now(), {"command": command.id}))

    app.dispatcher.register(COMMAND[0], handler, args={"block": str, "speed": float})
    pace = max(0.02, rtt / 10, 2.0 if profile.up.outages else 0.0)
    lifetime = 4 * rtt + 3600
    next_send, sent = sim.clock.now(), 0

    def tick() -> bool:
        nonlocal next_send, sent
        while sent < N_COMMANDS and sim.clock.now() >= next_send:
            sent += 1
            cmd = sign(Command(COMMAND[0], COMMAND[1], sim.clock.now(), lifetime, "op", key.key_id, sent), key)
            sim.ground.send(encode(cmd), priority=2)
            next_send += pace
        app.poll()
        return sent == N_COMMANDS and sim.ground.pending() == 0 and len(sim.received["g"]) >= 2 * N_COMMANDS

    end = sim.clock.now() + N_COMMANDS * pace + 200 * max(rtt, 1.0) + 3600
    while not tick() and sim.clock.now() < end:
        if not sim.step(until=next_send if sent < N_COMMANDS else None):
            sim.clock.advance(1.0)
    return _figures(name, profile, sim, executed, sent, wall0)


def _figures(name, profile, sim, executed, sent, wall0) -> dict[str, Any]:
    rtt = profile.rtt_s
    acked = [o for o in sim.outcomes["g"] if o.status == "acked" and o.stream == 0]
    times = [o.t - o.first_tx for o in acked]
    down = [decode(d.payload) for d in sim.received["g"] if not d.expired]
    app_acks = [m.command_id for m in down if isinstance(m, Ack)]
    g, f = sim.ground.counters, sim.flight.counters
    cmd_payload = len(pack(COMMAND[0])) + len(pack(COMMAND[1]))
    seal_overhead = (g.seal_overhead_bytes + f.seal_overhead_bytes) / max(1, g.copies_sent + f.copies_sent)
    first_copy_bytes = (g.payload_bytes + g.overhead_bytes) / max(1, sent) + seal_overhead
    scale = (lambda x: x / rtt) if rtt > 0 else (lambda x: None)
    return {
        "profile": name,
        "loss": profile.up.nominal_loss,
        "rtt_s": rtt,
        "sent": sent,
        "delivered": len(set(executed)),
        "duplicates": len(executed) - len(set(executed)) + len(app_acks) - len(set(app_acks)),
        "expired": g.expired_sent,
        "reports_delivered": sum(isinstance(m, Event) for m in down),
        "retransmissions_per_bundle": g.retransmissions / max(1, sent),
        "ack_rtt_median": scale(statistics.median(times)) if times else None,
        "ack_rtt_p95": scale(_percentile(times, 0.95)) if times else None,
        "ack_rtt_max": scale(max(times)) if times else None,
        "ack_median_s": statistics.median(times) if times else None,
        "payload_bytes": cmd_payload,
        "overhead_bytes": first_copy_bytes - cmd_payload,
        "seal_overhead_bytes": seal_overhead,
        "refused": {k: v for ep in (sim.ground, sim.flight) for k, v in ep.stats().items()
                    if k.startswith("refused_") and v},
        "redundancy_bytes": g.redundancy_bytes / max(1, sent),
        "retransmission_bytes": g.retransmission_bytes / max(1, sent),
        "ack_bytes": f.ack_bytes / max(1, sent),
        "uplink_bytes_per_command": sim.up.counters.bytes_sent / max(1, sent),
        "copies_final": sim.ground.stats()["copies_out"],
        "loss_up_estimated": sim.ground.estimate.loss_out,
        "loss_up_measured": sim.up.counters.dropped / max(1, sim.up.counters.sent),
        "mission_time_s": sim.clock.now() - 1000.0,
        "wall_time_s": time.monotonic() - wall0,
    }


def process_pings(name: str, folder: Path, seed: int = 1) -> dict[str, Any]:
    """A few pings through the three real processes; measured RTT per ping (first
    transmission of the command -> pong received at the station)."""
    keys = folder / "keys"
    generate_key(keys, "bench")
    with Stack(folder / "run", name, keys_dir=keys, seed=seed) as stack:
        stack.start_all()
        console = Console(stack.run_dir, keys_dir=keys, clock=stack.clock)
        ids = [console.send("ping") for _ in range(PINGS_PER_PROFILE)]
        wall = 20.0 + 20 * stack.link.rtt_s / stack.rate
        rtts = []
        for cid in ids:
            status = console.wait(cid, wall_timeout=wall)
            pong = console.wait_event(cid, "pong", wall_timeout=wall) if status.status == "accepted" else None
            if pong is not None and status.first_tx is not None:
                rtts.append(pong["received_at"] - status.first_tx)
        console.close()
    rtt = stack.link.rtt_s
    median = statistics.median(rtts) if rtts else None
    return {
        "ping_answered": len(rtts),
        "ping_rtt_s": median,
        "ping_rtt_processes": (median / rtt) if median is not None and rtt > 0 else None,
        "ping_clock_rate": stack.rate,
    }


def _check(row: dict[str, Any]) -> list[str]:
    misses = []
    if row["delivered"] != row["sent"]:
        misses.append("delivered")
    if row["duplicates"]:
        misses.append("duplicates")
    if row["overhead_bytes"] > 200:
        misses.append("overhead")
    if row["seal_overhead_bytes"] > 64:
        misses.append("seal overhead")
    median, p95 = row["ack_rtt_median"], row["ack_rtt_p95"]
    if median is not None and row["loss"] == 0 and median > 1.05:
        misses.append("median")
    if row["profile"] == "lunar-lossy" and (median > 1.1 or p95 > 2.2):
        misses.append("lossy")
    if row.get("ping_answered") != PINGS_PER_PROFILE:
        misses.append("process pings")
    return misses


def run(quiet: bool) -> dict[str, Any]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-link-") as tmp:
        for name in PROFILES:
            folder = Path(tmp) / name
            folder.mkdir()
            row = bench_profile(name, folder)
            (folder / "processes").mkdir()
            row.update(process_pings(name, folder / "processes"))
            row["targets_missed"] = _check(row)
            rows.append(row)
    if not quiet:
        _print(rows)
    return {"profiles": rows, "commands_per_profile": N_COMMANDS, "link_model": "link_emulator.channel (in-process)"}


def _print(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    def f(v, fmt="{:.3f}"):
        return "-" if v is None else fmt.format(v)

    table = Table(title="delivery over each link profile (times in RTTs; bytes per command)")
    for col in ("profile", "loss", "sent", "deliv", "dups", "retx/b", "ack med", "ack p95", "payload", "overhead",
                "seal", "redund.", "retx B", "ack B", "copies", "ping (procs)", "wall s", "targets"):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(r["profile"], f(r["loss"], "{:.0%}"), str(r["sent"]), str(r["delivered"]), str(r["duplicates"]),
                      f(r["retransmissions_per_bundle"], "{:.2f}"), f(r["ack_rtt_median"]), f(r["ack_rtt_p95"]),
                      str(r["payload_bytes"]), f(r["overhead_bytes"], "{:.0f}"), f(r["seal_overhead_bytes"], "{:.0f}"),
                      f(r["redundancy_bytes"], "{:.0f}"),
                      f(r["retransmission_bytes"], "{:.0f}"), f(r["ack_bytes"], "{:.0f}"), str(r["copies_final"]), f(r["ping_rtt_processes"]),
                      f(r["wall_time_s"], "{:.1f}"), ", ".join(r["targets_missed"]) or "met")
    Console().print(table)
