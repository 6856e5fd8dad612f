"""Operator actions end to end with the real processes (flight without a mission, link
emulator, ground station): each action is signed, crosses the link, and is answered; the
flight refuses them with ``unsupported`` while nothing runs; a tampered one is refused as
forged; refused-locally input never reaches the link; the station records it all in ground.rrd."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ground.console import Console, ConsoleError
from scenarios.run import Stack
from shared.auth import generate_key
from shared.protocol import OperatorAction

pytestmark = pytest.mark.slow


def test_actions_cross_the_link_and_are_answered(tmp_path):
    keys = tmp_path / "keys"
    generate_key(keys, "test")
    with Stack(tmp_path / "run", "local", keys_dir=keys) as stack:
        stack.start_all()
        c = Console(stack.run_dir, keys_dir=keys, clock=stack.clock)
        ids = [c.pause(), c.resume("remove_ctb.pull_bag"), c.abort(), c.retry(), c.skip("x"), c.autonomy("low"),
               c.adjust("restraint", dz=0.02, dyaw=5.0)]
        with pytest.raises(ConsoleError):
            c.adjust("restraint", dz=0.5)
        with pytest.raises(ConsoleError, match="no help request"):
            c.resume(request="h1")
        forged = OperatorAction("abort", "", "", {}, stack.clock.now(), 600.0, "op", "test", 999, b"\x00" * 32)
        c.submit_raw(forged)
        answers = [c.wait(i, wall_timeout=20) for i in [*ids, forged.id]]
        assert [a.status for a in answers] == ["rejected"] * 8
        assert {a.code for a in answers[:-1]} == {"unsupported"}, [(a.code, a.detail) for a in answers]
        assert answers[-1].code == "bad_mac"
        tree = c.request_tree()  # the flight without the simulation has no `tree`
        assert c.wait(tree, wall_timeout=20).code == "unknown_command"
        sent = c.conn.execute("SELECT COUNT(*) FROM commands").fetchone()[0]
        assert sent == 9  # the refused-locally ones never got a row
        c.close()
    rrd = stack.run_dir / "ground.rrd"
    res = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(rrd)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    printed = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "print", str(rrd)],
                             capture_output=True, text=True, timeout=120).stdout
    assert "operator/actions" in printed and "link/rejections" in printed and "link/up/bytes_sent" in printed
