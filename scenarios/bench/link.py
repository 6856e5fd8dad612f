"""``scenarios bench link``: the delivery protocol over every shipped link profile.

Per profile, 200 signed commands go up (paced over the run, so the disrupted profile's outages
fall in the middle) and the real :class:`flight.app.FlightApp` answers each with an Ack and a
``pong`` down. Both ends are the real delivery endpoints with their SQLite stores and their
seals (every copy of every bundle authenticated and encrypted: ``seal_overhead_bytes`` is what
that adds to each, measured over every copy both ways, and it is in ``overhead_bytes``); the link is
the emulator's own channel model (delay, jitter, loss, duplication, reordering, bandwidth queue,
outages) driven in-process on an event-driven clock, so a 44-minute round trip costs no wall
time and adds no timing noise. Times are multiples of the profile's nominal RTT.

``outage-burst`` runs the case where an outage used to be taken for loss instead: the operator
sends 6 commands in the first minute (each answered by an Ack and an Event) and then nothing,
and 5 s into the profile's 5-minute outage the robot asks for help with a 16 KB snapshot.
``bytes_amplification`` is what the flight put on the downlink over the bytes of the messages
delivered to the ground, as the issue measured it ("~1 MB down for ~18 KB of messages");
``bytes_amplification_both_ways`` adds the uplink (the ground's probes, which bring the link's
return to the flight, among it). ``after_outage_rtt`` is the time from the outage's end to the
help's delivery in RTTs, ``help_transmissions`` how often the 16 KB went out. The row is
one seed, as every row here; ``after_outage_seeds`` is the same run over 20 seeds (median, worst,
and the share that met both targets: a loss burst that takes the help's one transmission after
the outage costs an ack timeout more). ``planned`` is the same run with the outage in the
profile's contact plan instead: both ends know it, and the help goes once, at its end.

As a check of the whole chain, each profile also gets a few ``ping`` round trips through the
real processes (flight, link-emulator, ground station over Zenoh) on a SharedClock whose rate
makes one RTT last ~2 s of wall time (``ping_rtt_processes``: median measured RTT / profile RTT).
"""

from __future__ import annotations

import random
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from flight.app import FlightApp
from ground.console import Console
from scenarios.bench._linksim import LinkSim
from scenarios.run import Stack
from shared.auth import generate_key, sign
from shared.codec import pack
from shared.delivery import PRIORITY_CONTROL
from shared.link_profile import load_profile
from shared.operator_vocabulary import Action
from shared.outage import ContactPlan, PlannedGap
from shared.protocol import Ack, Command, Event, HelpRequest, decode, encode

PINGS_PER_PROFILE = 3
PROFILES = ("local", "iss", "lunar", "lunar-lossy", "mars-near", "mars-far", "disrupted", "outage-burst")
OUTAGE_PROFILES = ("outage-burst",)  # the outage workload below, not the 200 commands
N_COMMANDS = 200
COMMAND = ("run_block", {"block": "remove_ctb", "speed": 0.5})
OUTAGE_COMMANDS, OUTAGE_COMMAND_PACE_S = 6, 10.0  # before the outage; the ground is quiet after
HELP_AFTER_OUTAGE_START_S = 5.0
HELP_SNAPSHOT_BYTES = 16 * 1024
OUTAGE_SEEDS = range(1, 21)
MAX_AMPLIFICATION = 3.0
MAX_AFTER_OUTAGE_RTT = 1.5
LINKSIM_START = 1000.0  # mission time of the in-process link's start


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
            sim.ground.send(encode(cmd), priority=PRIORITY_CONTROL)
            next_send += pace
        app.poll()
        return sent == N_COMMANDS and sim.ground.pending() == 0 and len(sim.received["g"]) >= 2 * N_COMMANDS

    end = sim.clock.now() + N_COMMANDS * pace + 200 * max(rtt, 1.0) + 3600
    while not tick() and sim.clock.now() < end:
        if not sim.step(until=next_send if sent < N_COMMANDS else None):
            sim.clock.advance(1.0)
    return _figures(name, profile, sim, executed, sent, wall0)


def bench_outage(name: str, folder: Path, seed: int = 1, *, planned: bool = False) -> dict[str, Any]:
    """The operator's commands before the profile's first outage, and a help request with a
    16 KB snapshot made 5 s into it; figures of the bytes spent and of the resumption.
    ``planned``: the same outage as the profile's contact plan instead (both ends know it)."""
    wall0 = time.monotonic()
    profile = load_profile(name)
    outage = profile.down.outages[0]
    origin = LINKSIM_START  # the channels' start: the outage windows' origin
    if planned:
        profile = replace(
            profile, up=replace(profile.up, outages=()), down=replace(profile.down, outages=()),
            contact_plan=ContactPlan((PlannedGap(origin + outage.start_s, outage.duration_s),)),
        )
    key = generate_key(folder / "keys", "bench")[0]
    sim = LinkSim(profile, folder, seed=seed, start=origin)
    sim.auto_consume["f"] = False
    app = FlightApp(sim.flight, sim.clock, {key.key_id: key})
    executed: list[str] = []

    def handler(command: Command, flight: FlightApp) -> None:
        executed.append(command.id)
        flight.send_down(Event("remove_ctb", "done", flight.clock.now(), {"command": command.id}))

    app.dispatcher.register(COMMAND[0], handler, args={"block": str, "speed": float})
    out_end = origin + outage.end_s
    help_at = origin + outage.start_s + HELP_AFTER_OUTAGE_START_S
    last_command = origin + OUTAGE_COMMANDS * OUTAGE_COMMAND_PACE_S
    jpeg = random.Random(seed).randbytes(HELP_SNAPSHOT_BYTES)
    sizes: dict[int, int] = {}
    help_seq: int | None = None
    next_send, sent = origin, 0

    def tick() -> float | None:
        nonlocal next_send, sent, help_seq
        now = sim.clock.now()
        while next_send <= now and next_send < last_command:
            sent += 1
            cmd = sign(Command(COMMAND[0], COMMAND[1], now, 4 * profile.rtt_s + 3600, "op", key.key_id, sent), key)
            payload = encode(cmd)
            sizes[sim.ground.send(payload, priority=PRIORITY_CONTROL)[1]] = len(payload)
            next_send += OUTAGE_COMMAND_PACE_S
        if help_seq is None and now >= help_at:
            help_seq = app.send_down(HelpRequest(
                "h1", "remove_ctb/press_buckle", "unexpected_force", {"tried": ["press_buckle"]},
                [Action.RETRY, Action.ABORT], jpeg, now), PRIORITY_CONTROL)[1]
        app.poll()
        timers = [t for t in (next_send if next_send < last_command else None, help_at if help_seq is None else None)
                  if t is not None]
        return min(timers) if timers else None

    end = origin + outage.end_s + 3600
    while sim.clock.now() < end:
        until = tick()
        if until is None and sim.ground.pending() == 0 and sim.flight.pending() == 0 and len(executed) >= sent:
            break
        if not sim.step(until=until):
            sim.clock.advance(1.0)
    row = _figures(name, profile, sim, executed, sent, wall0)
    down = [d for d in sim.received["g"] if not d.expired]
    helps = [d for d in down if isinstance(decode(d.payload), HelpRequest)]
    up_delivered = sum(sizes[o.seq] for o in sim.outcomes["g"] if o.status == "acked" and o.stream == 0)
    down_delivered = sum(len(d.payload) for d in down)
    help_tx = sim.flight.store.conn.execute(
        "SELECT tx FROM outbox WHERE stream=? AND seq=?", (PRIORITY_CONTROL, help_seq)).fetchone()
    row.update({
        "bytes_sent": sim.down.counters.bytes_sent,
        "bytes_delivered": down_delivered,
        "bytes_amplification": sim.down.counters.bytes_sent / max(1, down_delivered),
        "bytes_amplification_both_ways": (sim.up.counters.bytes_sent + sim.down.counters.bytes_sent)
        / max(1, up_delivered + down_delivered),
        "after_outage_rtt": (helps[0].received_at - out_end) / profile.rtt_s if helps else None,
        "help_transmissions": help_tx[0] if help_tx else None,
        "outage_s": outage.duration_s,
        "loss_down_estimated": sim.flight.estimate.loss_out,
        "loss_down_measured": sim.down.counters.dropped_loss / max(1, sim.down.counters.sent - sim.down.counters.dropped_outage),
        "copies_down_final": sim.flight.stats()["copies_out"],
        "probes": sim.ground.counters.probes + sim.flight.counters.probes,
        "probe_bytes": sim.ground.counters.probe_bytes + sim.flight.counters.probe_bytes,
    })
    return row


def _outage_seeds(name: str, folder: Path) -> dict[str, Any]:
    """The outage workload over more seeds: how the figure of one seed spreads."""
    rows = []
    for seed in OUTAGE_SEEDS:
        sub = folder / f"seed-{seed}"
        sub.mkdir()
        rows.append(bench_outage(name, sub, seed))
    after = [r["after_outage_rtt"] for r in rows]
    amp = [r["bytes_amplification"] for r in rows]
    return {
        "seeds": len(rows),
        "after_outage_rtt_median": statistics.median(after),
        "after_outage_rtt_max": max(after),
        "bytes_amplification_median": statistics.median(amp),
        "bytes_amplification_max": max(amp),
        "bytes_amplification_both_ways_median": statistics.median(r["bytes_amplification_both_ways"] for r in rows),
        "met_both": sum(a <= MAX_AFTER_OUTAGE_RTT and b <= MAX_AMPLIFICATION for a, b in zip(after, amp)) / len(rows),
    }


def _figures(name, profile, sim, executed, sent, wall0) -> dict[str, Any]:
    rtt = profile.rtt_s
    acked = [o for o in sim.outcomes["g"] if o.status == "acked" and o.stream == 0]
    times = [o.t - o.first_tx for o in acked]
    waits = [acked_at - created for created, acked_at in sim.ground.store.conn.execute(
        "SELECT created, acked_at FROM outbox WHERE stream=0 AND acked_at IS NOT NULL")]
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
        # from the command's making, not its first transmission: a command made in an outage waits unsent
        "ack_rtt_p95_from_made": scale(_percentile(waits, 0.95)) if waits else None,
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
    if median is not None and row["loss"] == 0 and median > 1.05 and row["profile"] not in OUTAGE_PROFILES:
        misses.append("median")
    if row["profile"] == "lunar-lossy" and (median > 1.1 or p95 > 2.2):
        misses.append("lossy")
    if row["profile"] in OUTAGE_PROFILES:
        if row["bytes_amplification"] > MAX_AMPLIFICATION:
            misses.append("amplification")
        if row["after_outage_rtt"] is None or row["after_outage_rtt"] > MAX_AFTER_OUTAGE_RTT:
            misses.append("after outage")
    if row.get("ping_answered") != PINGS_PER_PROFILE:
        misses.append("process pings")
    return misses


def run(quiet: bool) -> dict[str, Any]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-link-") as tmp:
        for name in PROFILES:
            folder = Path(tmp) / name
            folder.mkdir()
            if name in OUTAGE_PROFILES:
                row = bench_outage(name, folder)
                (folder / "seeds").mkdir()
                row["after_outage_seeds"] = _outage_seeds(name, folder / "seeds")
                (folder / "planned").mkdir()
                plan = bench_outage(name, folder / "planned", planned=True)
                row["planned"] = {k: plan[k] for k in ("bytes_amplification", "bytes_amplification_both_ways",
                                                       "after_outage_rtt", "help_transmissions", "probes",
                                                       "delivered", "duplicates")}
            else:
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
    for r in rows:
        if r["profile"] in OUTAGE_PROFILES:
            spread = r["after_outage_seeds"]
            Console().print(
                f"{r['profile']}: {r['outage_s']:.0f} s outage, help {HELP_SNAPSHOT_BYTES // 1024} KB sent "
                f"{r['help_transmissions']}x; bytes sent / delivered {r['bytes_amplification']:.2f} down "
                f"({r['bytes_amplification_both_ways']:.2f} both ways); help {f(r['after_outage_rtt'], '{:.2f}')} RTT after the "
                f"outage; over {spread['seeds']} seeds: median {spread['after_outage_rtt_median']:.2f} RTT / "
                f"{spread['bytes_amplification_median']:.2f}x, worst {spread['after_outage_rtt_max']:.2f} RTT / "
                f"{spread['bytes_amplification_max']:.2f}x, both met in {spread['met_both']:.0%}; the same outage "
                f"planned: {r['planned']['bytes_amplification']:.2f}x, {r['planned']['after_outage_rtt']:.2f} RTT, "
                f"help sent {r['planned']['help_transmissions']}x")
