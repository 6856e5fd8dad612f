"""`scenarios run remove-ctb` as a command: bad arguments refused before anything starts,
and SIGTERM during a trial stops the three processes and still writes summary.json."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from scenarios.__main__ import app
from scenarios.run import with_outages
from scenarios.sweep import SUMMARY_KEYS
from shared.link_profile import load_profile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.mark.parametrize("argv, words", [
    (["remove-ctb", "--fault", "plan_failures:count=-1"], "plan_failures"),
    (["remove-ctb", "--fault", "no_such_fault"], "no_such_fault"),
    (["remove-ctb", "--mode", "manual"], "--mode: must be one of supervisory, teleop, got 'manual'"),
    (["remove-ctb", "--time-limit", "-5"], "--time-limit: must be > 0 s (mission time), got -5.0"),
    (["fly-to-mars"], "mission: must be one of ping, remove-ctb"),
    (["inspect-rack", "--mode", "teleop"], "only in supervisory mode"),
    (["ping", "--fault", "estop_fault:at_s=1"], "takes no --fault"),
    (["remove-ctb", "--link", "venus"], "no profile named 'venus'"),
    (["ping", "--link", "EMPTY"], "the file is empty"),
    (["remove-ctb", "--link", "BROKEN"], "name: unknown field"),
])
def test_bad_arguments_are_refused_before_anything_starts(tmp_path, argv, words):
    out = tmp_path / "run"
    (tmp_path / "EMPTY.yaml").write_text("")
    (tmp_path / "BROKEN.yaml").write_text("name: x\ndefaults: {delay_s: 1}\n")
    argv = [str(tmp_path / f"{a}.yaml") if a in ("EMPTY", "BROKEN") else a for a in argv]
    result = CliRunner().invoke(app, ["run", *argv, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert words in result.output
    assert not (out / "clock.bin").exists()


@pytest.mark.slow
def test_sigterm_stops_the_three_processes_and_writes_the_summary(tmp_path):
    run_dir = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "scenarios", "run", "remove-ctb", "--link", "local", "--out",
                             str(run_dir), "--json"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "MUJOCO_GL": "egl"})
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (run_dir / "ground.db").exists():
            time.sleep(0.2)
        time.sleep(2.0)
        children = [int(p) for p in subprocess.check_output(["pgrep", "-P", str(proc.pid)]).split()]
        assert len(children) == 3
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err.decode()[-2000:]
    for pid in children:
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert all(k in summary for k in SUMMARY_KEYS)
    assert summary["mode"] == "supervisory" and summary["outcome"] == "failed"
    assert summary["failure_reason"].startswith("interrupted")
    assert json.loads(out) == json.loads(json.dumps(summary))


def test_a_trials_link_outages_become_windows_of_its_own_profile(tmp_path):
    path = with_outages("lunar", [{"start_s": 10.0, "duration_s": 30.0}], tmp_path)
    profile = load_profile(path)
    assert path.parent == tmp_path and profile.name == "lunar"
    assert profile.outages_from == "first_uplink"  # timed from the command, at any clock rate
    assert load_profile("lunar").outages_from == "start"
    for direction in (profile.up, profile.down):
        assert (10.0, 30.0) in [(o.start_s, o.duration_s) for o in direction.outages]
    base = load_profile("lunar")
    assert profile.up.nominal_delay_s == base.up.nominal_delay_s  # nothing else changed
