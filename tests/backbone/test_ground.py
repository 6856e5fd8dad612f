"""The ground console and CLI without a link: argument parsing, keys, clear errors, and the
station's tables filled by a Console the way `ground send` does it."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from ground.cli import app
from ground.console import Console, ConsoleError, parse_args
from ground.records import create_tables
from shared.auth import Verifier, load_keys
from shared.clock import ManualClock
from shared.protocol import decode
from shared.store import Store
from shared.tls import load_identity, make_pki


def test_parse_args():
    assert parse_args(["n=3", "x=2.5", "on=true", "name=ctb", "v=[1,2]"]) == {
        "n": 3, "x": 2.5, "on": True, "name": "ctb", "v": [1, 2]}
    with pytest.raises(ConsoleError, match="key=value"):
        parse_args(["oops"])


def test_keys_generate_cli(tmp_path):
    result = CliRunner().invoke(app, ["keys", "generate", "--keys", str(tmp_path), "--key-id", "ops1"])
    assert result.exit_code == 0, result.output
    assert "ops1" in load_keys(tmp_path)
    again = CliRunner().invoke(app, ["keys", "generate", "--keys", str(tmp_path), "--key-id", "ops1"])
    assert again.exit_code == 2


def test_keys_tls_cli_makes_the_ca_and_the_three_certificates(tmp_path):
    tls = tmp_path / "tls"
    result = CliRunner().invoke(app, ["keys", "tls", "--dir", str(tls), "--flight-host", "10.0.0.2"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in tls.iterdir()} == {"ca.pem", "ca.key", "ground.pem", "ground.key", "flight.pem",
                                               "flight.key", "link-bridge.pem", "link-bridge.key"}
    assert load_identity(tls, "flight").common_name == "r2-flight"
    again = CliRunner().invoke(app, ["keys", "tls", "--dir", str(tls)])
    assert again.exit_code == 2 and "exists" in again.output and "--force" in again.output
    bad = CliRunner().invoke(app, ["keys", "tls", "--dir", str(tmp_path / "b"), "--ground-host", "a b"])
    assert bad.exit_code == 2 and "'a b'" in bad.output and not (tmp_path / "b").exists()


def test_station_refuses_missing_certificates_and_clear_listeners_naming_them(tmp_path):
    result = CliRunner().invoke(app, ["station", "--run-dir", str(tmp_path / "run"), "--tls", str(tmp_path / "none")])
    said = "".join(result.output.split())  # rich wraps long lines, even inside a path
    assert result.exit_code == 2 and "none/ca.pem:file:missing" in said and "groundkeystls" in said
    make_pki(tmp_path / "tls")
    result = CliRunner().invoke(app, ["station", "--run-dir", str(tmp_path / "run"), "--tls", str(tmp_path / "tls"),
                                      "--listen", "tcp/127.0.0.1:7447"])
    assert result.exit_code == 2 and "listens on TLS only" in " ".join(result.output.split())
    assert isinstance(result.exception, SystemExit)  # a clean exit, no traceback


def test_console_needs_a_station(tmp_path):
    with pytest.raises(ConsoleError, match="ground station"):
        Console(tmp_path)
    result = CliRunner().invoke(app, ["status", "--run-dir", str(tmp_path)])
    assert result.exit_code == 2


def test_console_signs_with_monotonic_sequences(tmp_path):
    store = Store(tmp_path / "ground.db")
    with store.transaction() as conn:
        create_tables(conn)
        store.put("station", {"clock": "wall", "profile": None})
    CliRunner().invoke(app, ["keys", "generate", "--keys", str(tmp_path / "keys"), "--key-id", "k"])
    clock = ManualClock(50.0)
    ids = [Console(tmp_path, keys_dir=tmp_path / "keys", clock=clock).send("ping") for _ in range(3)]
    assert ids == ["op.1", "op.2", "op.3"]
    verifier = Verifier(load_keys(tmp_path / "keys"))
    payloads = [r[0] for r in store.conn.execute("SELECT payload FROM commands ORDER BY rowid")]
    for raw in payloads:
        verifier.verify(decode(raw), now=51.0)
    console = Console(tmp_path, keys_dir=tmp_path / "nokeys", clock=clock)
    with pytest.raises(ConsoleError, match="keys generate"):
        console.send("ping")
    assert [p.id for p in Console(tmp_path, clock=clock).pending()] == ids


def test_keys_rotate_cli(tmp_path):
    runner = CliRunner()
    assert runner.invoke(app, ["keys", "generate", "--keys", str(tmp_path), "--key-id", "ops1"]).exit_code == 0
    result = runner.invoke(app, ["keys", "rotate", "--keys", str(tmp_path), "--key-id", "ops1"])
    assert result.exit_code == 0, result.output
    assert "epoch 2" in result.output and load_keys(tmp_path)["ops1"].epoch == 2
    missing = runner.invoke(app, ["keys", "rotate", "--keys", str(tmp_path), "--key-id", "nope"])
    assert missing.exit_code == 2 and "nope.key" in missing.output and "Traceback" not in missing.output
    assert not list(tmp_path.glob("nope*"))


def test_status_says_when_the_station_hears_nothing_from_the_flight(tmp_path):
    store = Store(tmp_path / "ground.db")
    with store.transaction() as conn:
        create_tables(conn)
        store.put("station", {"clock": "wall", "profile": None})
    stats = {"srtt": 2.6, "loss_out": 0.0, "loss_in": 0.01, "copies_out": 1, "pending": 2, "retransmissions": 0}
    for in_outage in (False, True):
        with store.transaction():
            store.put("delivery", {**stats, "in_outage": in_outage})
        result = CliRunner().invoke(app, ["status", "--run-dir", str(tmp_path)])
        assert result.exit_code == 0, result.output
        assert ("an outage, probing" in " ".join(result.output.split())) == in_outage, result.output
