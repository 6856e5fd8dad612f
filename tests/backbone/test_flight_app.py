"""The flight application behind the delivery layer: only authentic, fresh, known, well-formed
commands reach a handler; everything else comes back down as a Rejection with its reason."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import pytest

from flight.app import REJECTIONS_BURST, REJECTIONS_PER_S, FlightApp
from shared.auth import generate_key, rotate_key, sign
from shared.link_profile import LinkProfile
from shared.protocol import Ack, Command, Event, OperatorAction, Rejection, decode, encode
from shared.seal import SealSetupError
from shared.seal_state import state_path
from shared.tls import make_pki
from scenarios.bench._linksim import LinkSim, direction

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def rig(tmp_path):
    key = generate_key(tmp_path / "keys", "k1")[0]
    d = direction(0.5, loss=0.2, dup=0.05, reorder=0.05)
    sim = LinkSim(LinkProfile("t", "<t>", d, d), tmp_path)
    app = FlightApp(sim.flight, sim.clock, {"k1": key})
    sim.auto_consume["f"] = False  # the FlightApp takes the flight inbox
    calls: list[Command] = []
    app.dispatcher.register("move", lambda c, a: calls.append(c), args={"dx": float, "fast": bool}, required=("dx",))
    return sim, app, key, calls


def test_rejections_with_reasons_and_handlers_never_see_bad_commands(rig):
    sim, app, key, calls = rig
    now = sim.clock.now()

    def cmd(seq, name="move", args=None, issued=None, lifetime=60.0):
        return Command(name, {"dx": 0.1} if args is None else args, now if issued is None else issued, lifetime,
                       "op", "k1", seq)

    good = sign(cmd(1), key)
    sent = [
        ("op.1", None, encode(good)),
        ("op.1", "replay", encode(good)),  # the same bytes again
        ("op.2", "bad_mac", encode(dataclasses.replace(sign(cmd(2), key), args={"dx": 9.0}))),
        ("op.3", "unsigned", encode(cmd(3))),
        ("op.4", "unknown_key", encode(dataclasses.replace(sign(cmd(4), key), key_id="k9"))),
        ("op.5", "expired", encode(sign(cmd(5, issued=now - 100.0), key))),
        ("op.6", "unknown_command", encode(sign(cmd(6, name="selfdestruct", args={}), key))),
        ("op.7", "bad_args", encode(sign(cmd(7, args={"dx": "far"}), key))),
        ("op.8", "bad_args", encode(sign(cmd(8, args={}), key))),
        ("op.9", "oversized", encode(sign(cmd(9, args={"dx": 1.0, "fast": True, **{f"p{i}": "x" * 100 for i in range(50)}}), key))),
        ("", "malformed", b"\x93\x01\x01\xa4junk"),
        ("", "malformed", b"\xc1"),
        ("op.10", "unsupported", encode(sign(OperatorAction("retry", "a.b", "", {}, now, 60.0, "op", "k1", 10), key))),
        ("op.11", None, encode(sign(cmd(11, args={"dx": 2, "fast": False}), key))),
    ]
    for _, _, payload in sent:
        sim.ground.send(payload)

    def flight_tick() -> bool:
        app.poll()
        return len(sim.received["g"]) >= len(sent)

    sim.run_until(flight_tick, 120.0)
    deliveries = [decode(d.payload) for d in sim.received["g"]]
    rejections = [(m.command_id, m.code) for m in deliveries if isinstance(m, Rejection)]
    acks = [m.command_id for m in deliveries if isinstance(m, Ack)]
    assert acks == ["op.1", "op.11"]
    assert rejections == [(cid, code) for cid, code, _ in sent if code]
    assert [c.id for c in calls] == ["op.1", "op.11"]
    assert all(m.detail for m in deliveries if isinstance(m, Rejection))


def test_ping_pong_and_replay_window_survives_restart(rig):
    sim, app, key, _ = rig
    ping = sign(Command("ping", {}, sim.clock.now(), 60.0, "op", "k1", 1), key)
    sim.ground.send(encode(ping))

    def tick() -> bool:
        app.poll()
        return len(sim.received["g"]) >= 2

    sim.run_until(tick, 60.0)
    got = [decode(d.payload) for d in sim.received["g"]]
    pong = next(m for m in got if isinstance(m, Event))
    assert pong.name == "pong" and pong.data == {"command": "op.1", "issued_at": ping.issued_at}
    # a restarted flight still remembers the used sequence number
    sim.restart("f")
    app2 = FlightApp(sim.flight, sim.clock, {"k1": key})
    sim.ground.send(encode(ping))

    def tick2() -> bool:
        app2.poll()
        return len(sim.received["g"]) >= 3

    sim.run_until(tick2, 60.0)
    last = decode(sim.received["g"][-1].payload)
    assert isinstance(last, Rejection) and last.code == "replay"


def test_a_harness_file_that_is_not_json_is_named_and_nothing_starts(tmp_path):
    from typer.testing import CliRunner

    from flight.__main__ import app as flight_cli

    bad = tmp_path / "faults.txt"
    bad.write_text("marker_displaced, please")
    result = CliRunner().invoke(flight_cli, ["--run-dir", str(tmp_path / "run"), "--faults", str(bad)])
    assert result.exit_code == 2
    assert f"--faults {bad}: not valid JSON" in result.output
    assert not (tmp_path / "run" / "flight.db").exists()


def test_a_command_captured_in_one_run_is_refused_in_a_new_run_under_the_same_key(tmp_path):
    """Run 1 sends a ping; an eavesdropper keeps every bundle it saw go up, and the link loses the
    first copy (its counter never reaches the flight). Run 2 has fresh databases on both sides
    and the same key folder: it cannot start under the epoch run 1 used (a fresh store would take
    the lost copy, authentic and never seen, for its own sequence 1), and once a new epoch is set
    up the captured bundles, the lost one too, are refused by the seal before anything reads
    them (no handler, no Rejection), and run 2's own first command, with the very same id op.1,
    runs."""
    keys = tmp_path / "keys"
    key = generate_key(keys, "k1")[0]
    d = direction(0.5)
    captured: list[bytes] = []

    def one_run(folder, replay: list[bytes], lose_first: bool) -> tuple[FlightApp, LinkSim, list[str]]:
        folder.mkdir()
        sim = LinkSim(LinkProfile("t", "<t>", d, d), folder, keys_dir=keys)
        offer = sim.up.offer

        def overheard(raw: bytes) -> None:
            captured.append(raw)
            if not (lose_first and len(captured) == 1):
                offer(raw)

        sim.up.offer = overheard
        app = FlightApp(sim.flight, sim.clock, {"k1": key})
        sim.auto_consume["f"] = False
        ran: list[str] = []
        app.dispatcher.register("move", lambda c, a: ran.append(c.id), args={"dx": float}, required=("dx",))
        for raw in replay:
            sim.flight.receive(raw)
        sim.run_until(lambda: app.poll() > 100, 5.0)
        cmd = sign(Command("move", {"dx": 0.1}, sim.clock.now(), 60.0, "op", "k1", 1), key)
        sim.ground.send(encode(cmd))
        sim.run_until(lambda: app.poll() >= 0 and len(sim.received["g"]) >= 1, 30.0)
        return app, sim, ran

    app1, sim1, ran1 = one_run(tmp_path / "run1", [], lose_first=True)
    assert ran1 == ["op.1"] and sim1.ground.stats()["retransmissions"] >= 1  # the lost copy went again
    sim1.close()
    replay = list(captured)
    (tmp_path / "run2-same-epoch").mkdir()
    with pytest.raises(SealSetupError, match="already carried another session's bundles"):
        LinkSim(LinkProfile("t", "<t>", d, d), tmp_path / "run2-same-epoch", keys_dir=keys)
    rotate_key(keys, "k1")
    app2, sim2, ran2 = one_run(tmp_path / "run2", replay, lose_first=False)
    assert ran2 == ["op.1"] and app2.executed == 1  # run 2's own, once; the captured ones never
    got = [decode(x.payload) for x in sim2.received["g"]]
    assert [type(m).__name__ for m in got] == ["Ack"]
    assert sim2.flight.stats()["refused_wrong_epoch"] == len(replay) > 1


def test_rejections_are_rate_limited_per_source(rig):
    sim, app, key, calls = rig
    now = sim.clock.now()
    for i in range(1, 41):  # one source floods with unsigned commands
        sim.ground.send(encode(Command("move", {"dx": 0.1}, now, 60.0, "op", "k1", i)))
    sim.ground.send(encode(Command("move", {"dx": 0.1}, now, 60.0, "eve", "k1", 1)))  # another source

    def flight_tick() -> bool:
        app.poll()
        return app.rejections_suppressed + REJECTIONS_BURST + 1 >= 41 and sim.flight.pending() == 0

    sim.run_until(flight_tick, 60.0)
    sim.run_until(lambda: False, 5.0)
    rejections = [decode(x.payload) for x in sim.received["g"]]
    by_source = [r.command_id.split(".")[0] for r in rejections if isinstance(r, Rejection)]
    elapsed = sim.clock.now() - now
    assert by_source.count("eve") == 1
    assert REJECTIONS_BURST <= by_source.count("op") <= REJECTIONS_BURST + elapsed * REJECTIONS_PER_S + 1
    assert app.rejections_suppressed == 40 - by_source.count("op") > 0
    assert calls == []


def test_a_flight_that_lost_its_link_state_refuses_to_start_and_says_why(tmp_path):
    """It refuses the key's epoch (what it received under it cannot be known) until a new one
    is set up: a clean message naming the file and the way out, exit 2, no traceback."""
    keys = tmp_path / "keys"
    generate_key(keys, "k1")
    state_path(keys, "k1", "f").unlink()
    make_pki(keys / "tls")
    run = subprocess.run([sys.executable, "-m", "flight", "--run-dir", str(tmp_path / "f"), "--keys", str(keys),
                          "--tls", str(keys / "tls")],
                         cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
                         timeout=60)
    said = " ".join((run.stdout + run.stderr).split())
    assert run.returncode == 2 and "Traceback" not in said, said
    assert "k1.f.state: no link state" in said and "epoch 1 is refused" in said and "ground keys rotate" in said
