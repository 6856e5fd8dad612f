"""The main job: start the three processes of one trial, play the operator, judge, summarise.

:class:`Stack` starts ``flight`` (the clock master), ``ground station`` and ``link-emulator``
as processes on free loopback ports in a fresh run folder, with one SharedClock whose rate makes
the profile's round trip last about :data:`TARGET_RTT_WALL_S` of wall time, and stops them by
PID. :func:`run_ping` is the ``ping`` mission: one command through the ground Console, its
acknowledgement and its ``pong``, the measured round trip against the profile's.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ground.console import Console
from shared.auth import DEFAULT_KEYS_DIR, generate_key, load_keys
from shared.clock import SharedClock
from shared.link_profile import LinkProfile, load_profile

__all__ = ["Stack", "run_ping", "free_port", "clock_rate_for", "new_run_dir", "TARGET_RTT_WALL_S"]

ROOT = Path(__file__).resolve().parents[1]
TARGET_RTT_WALL_S = 2.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def clock_rate_for(profile: LinkProfile, rtt_wall_s: float = TARGET_RTT_WALL_S) -> float:
    """Mission seconds per wall second so the round trip takes ``rtt_wall_s`` (never slower
    than real time)."""
    return max(1.0, profile.rtt_s / rtt_wall_s)


def new_run_dir(mission: str, base: Path = ROOT / "runs") -> tuple[str, Path]:
    run_id = f"{time.strftime('%Y%m%d-%H%M%S')}-{mission}-{os.getpid()}"
    path = base / run_id
    path.mkdir(parents=True)
    latest = base / "latest"
    try:
        if latest.is_symlink() or not latest.exists():
            latest.unlink(missing_ok=True)
            latest.symlink_to(run_id)
    except OSError:
        pass
    return run_id, path


def _wait(predicate, wall_s: float, what: str, procs: dict[str, subprocess.Popen] | None = None) -> None:
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        if predicate():
            return
        for name, p in (procs or {}).items():
            if p.poll() is not None:
                raise RuntimeError(f"{name} exited with code {p.returncode} while waiting for {what}")
        time.sleep(0.02)
    raise RuntimeError(f"timed out after {wall_s:g} s waiting for {what}")


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _kv(db: Path, key: str) -> Any:
    if not db.exists():
        return None
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1.0)
        try:
            row = conn.execute("SELECT value FROM kv WHERE key=?", (key,)).fetchone()
        finally:
            conn.close()
    except sqlite3.Error:
        return None
    return json.loads(row[0]) if row else None


@dataclass
class Stack:
    """Flight, ground station and link emulator of one run, as processes."""

    run_dir: Path
    profile: str
    seed: int = 0
    rate: float | None = None
    keys_dir: Path = DEFAULT_KEYS_DIR
    ground_port: int = field(default_factory=free_port)
    flight_port: int = field(default_factory=free_port)
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.link = load_profile(self.profile)
        self.rate = self.rate or clock_rate_for(self.link)
        self.clock_path = self.run_dir / "clock.bin"
        if not self.clock_path.exists():
            SharedClock.create(self.clock_path, rate=self.rate, start=0.0)
        self.clock = SharedClock(self.clock_path)

    # ------------------------------------------------------------ processes
    def argv(self, name: str) -> list[str]:
        py, clock = sys.executable, str(self.clock_path)
        if name == "flight":
            return [py, "-m", "flight", "--listen", f"tcp/127.0.0.1:{self.flight_port}", "--run-dir", str(self.run_dir),
                    "--clock", clock, "--clock-master", "--profile", self.profile, "--keys", str(self.keys_dir)]
        if name == "ground":
            return [py, "-m", "ground", "station", "--listen", f"tcp/127.0.0.1:{self.ground_port}",
                    "--run-dir", str(self.run_dir), "--clock", clock, "--profile", self.profile]
        if name == "link-emulator":
            return [py, "-m", "link_emulator", "--profile", self.profile,
                    "--ground-connect", f"tcp/127.0.0.1:{self.ground_port}",
                    "--flight-connect", f"tcp/127.0.0.1:{self.flight_port}",
                    "--clock", clock, "--seed", str(self.seed), "--log-dir", str(self.run_dir)]
        raise KeyError(name)

    def start(self, name: str) -> subprocess.Popen:
        with open(self.run_dir / f"{name}.out", "ab") as log:
            proc = subprocess.Popen(self.argv(name), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.procs[name] = proc
        return proc

    def start_ends(self, wall_s: float = 30.0) -> None:
        """Flight and ground station, listening."""
        self.start("flight")
        self.start("ground")
        _wait(lambda: _port_open(self.flight_port) and _port_open(self.ground_port), wall_s, "flight and ground to listen", self.procs)
        _wait(lambda: _kv(self.run_dir / "ground.db", "station") is not None, wall_s, "the ground station", self.procs)

    def start_link(self, wall_s: float = 30.0) -> None:
        """The emulator, and wait until both ends see its subscribers (nothing sent is lost
        to a half-open bridge)."""
        self.start("link-emulator")
        _wait(self.link_present, wall_s, "the link emulator to join both networks", self.procs)

    def link_present(self) -> bool:
        g = _kv(self.run_dir / "ground.db", "delivery") or {}
        f = _kv(self.run_dir / "flight.db", "flight") or {}
        return bool(g.get("link_present") and f.get("link_present"))

    def start_all(self) -> None:
        self.start_ends()
        self.start_link()

    def stop(self, name: str, sig: int = signal.SIGTERM, wall_s: float = 10.0) -> int | None:
        proc = self.procs.pop(name, None)
        if proc is None or proc.poll() is not None:
            return proc.returncode if proc else None
        proc.send_signal(sig)
        try:
            return proc.wait(wall_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            return proc.wait(5)

    def kill(self, name: str) -> None:
        """SIGKILL: no clean-up at all."""
        self.stop(name, signal.SIGKILL)

    def stop_all(self) -> None:
        for name in ("link-emulator", "ground", "flight"):
            self.stop(name)

    def __enter__(self) -> "Stack":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()

    # ------------------------------------------------------------ figures
    def link_counters(self) -> dict[str, Any] | None:
        """The emulator's last counters line (its final one once it has stopped)."""
        path = self.run_dir / "link-counters.jsonl"
        if not path.exists():
            return None
        lines = path.read_text().strip().splitlines()
        return json.loads(lines[-1]) if lines else None


def ensure_key(keys_dir: Path = DEFAULT_KEYS_DIR, say=print) -> None:
    """The demo's development key: made once, and the operator is told."""
    if keys_dir.is_dir() and load_keys(keys_dir):
        return
    key, path = generate_key(keys_dir, "dev")
    say(f"no operator key found: generated a DEVELOPMENT key {key.key_id!r} at {path} "
        "(use `ground keys generate` for a real one)")


def run_ping(*, link: str = "lunar", seed: int = 0, out: Path | None = None, time_limit: float | None = None,
             keys_dir: Path = DEFAULT_KEYS_DIR, say=print) -> dict[str, Any]:
    """The ``ping`` mission; returns the summary (also written to ``summary.json``)."""
    wall0 = time.monotonic()
    if out is None:
        run_id, run_dir = new_run_dir("ping")
    else:
        run_dir = Path(out)
        run_dir.mkdir(parents=True, exist_ok=True)
        run_id = run_dir.name
    ensure_key(keys_dir, say)
    stack = Stack(run_dir, link, seed=seed, keys_dir=keys_dir)
    profile = stack.link
    wait_wall = time_limit if time_limit else 30.0 + 10 * profile.rtt_s / stack.rate
    say(f"run {run_id}: ping over {profile.name} (RTT {profile.rtt_s:.2f} s), clock x{stack.rate:.1f}, in {run_dir}")
    summary: dict[str, Any] = {
        "run_id": run_id, "mission": "ping", "mode": "supervisory", "link": profile.name, "seed": seed,
        "faults": [], "outcome": "failed", "failure_reason": None, "help_requests": 0, "operator_commands": 0,
        "sim_time_s": None, "wall_time_s": None, "bytes_up": None, "bytes_down": None,
        "bytes_by_type": {"up": {}, "down": {}}, "recordings": [], "clock_rate": stack.rate,
        "rtt_profile_s": profile.rtt_s, "logs": str(run_dir),
    }
    t_start = None
    try:
        with stack:
            stack.start_all()
            console = Console(run_dir, keys_dir=keys_dir, clock=stack.clock)
            t_start = stack.clock.now()
            cid = console.send("ping")
            summary["operator_commands"] = 1
            status = console.wait(cid, wall_timeout=wait_wall)
            pong = console.wait_event(cid, "pong", wall_timeout=wait_wall) if status.status == "accepted" else None
            summary.update(_ping_figures(console, cid, status, pong, profile))
            summary["sim_time_s"] = stack.clock.now() - t_start
            console.close()
    except RuntimeError as exc:
        summary["failure_reason"] = f"could not run: {exc}"
        summary["could_not_run"] = True
    counters = stack.link_counters()
    if counters:
        summary["bytes_up"] = counters["up"]["bytes_sent"]
        summary["bytes_down"] = counters["down"]["bytes_sent"]
    summary["bytes_by_type"] = _bytes_by_type(run_dir)
    summary["wall_time_s"] = time.monotonic() - wall0
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _ping_figures(console: Console, cid: str, status, pong, profile: LinkProfile) -> dict[str, Any]:
    figures: dict[str, Any] = {"command_id": cid, "command_status": status.status}
    if status.status != "accepted":
        figures["failure_reason"] = f"ping {status.status}: {status.code or 'no answer in time'} {status.detail or ''}".strip()
        return figures
    if pong is None:
        figures["failure_reason"] = "ping accepted but no pong came down in time"
        return figures
    rtt = pong["received_at"] - status.first_tx if status.first_tx is not None else None
    figures.update(
        outcome="success",
        rtt_measured_s=rtt,  # first transmission of the command -> pong received
        issue_to_pong_s=pong["received_at"] - status.issued_at,
        issue_to_ack_s=status.answered_at - status.issued_at,
        rtt_ratio=(rtt / profile.rtt_s) if rtt is not None and profile.rtt_s > 0 else None,
    )
    return figures


def _bytes_by_type(run_dir: Path) -> dict[str, dict[str, int]]:
    """Application payload bytes per message type (the bundle framing is in bytes_up/down)."""
    out: dict[str, dict[str, int]] = {"up": {}, "down": {}}
    db = run_dir / "ground.db"
    if not db.exists():
        return out
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1.0)
    try:
        for kind, n in conn.execute("SELECT kind, SUM(LENGTH(payload)) FROM commands GROUP BY kind"):
            out["up"]["Command" if kind == "command" else "OperatorAction"] = n
        for kind, n in conn.execute("SELECT type, SUM(size) FROM downlink GROUP BY type"):
            out["down"][kind] = n
    except sqlite3.Error:
        pass
    finally:
        conn.close()
    return out


def print_summary(summary: dict[str, Any], say=print) -> None:
    say(f"outcome: {summary['outcome']}" + (f" ({summary['failure_reason']})" if summary.get("failure_reason") else ""))
    if summary.get("rtt_measured_s") is not None:
        ratio = summary.get("rtt_ratio")
        say(f"round trip: measured {summary['rtt_measured_s']:.3f} s vs profile {summary['rtt_profile_s']:.3f} s"
            + (f" (x{ratio:.4f})" if ratio else "")
            + f"; issue->ack {summary['issue_to_ack_s']:.3f} s, issue->pong {summary['issue_to_pong_s']:.3f} s")
    say(f"bytes on the link: up {summary['bytes_up']}, down {summary['bytes_down']}; by type {summary['bytes_by_type']}")
    say(f"mission time {summary['sim_time_s'] and round(summary['sim_time_s'], 2)} s, wall {summary['wall_time_s']:.2f} s")
    say(f"logs and databases: {summary['logs']} (summary.json, flight.log, ground.log, link-emulator.out, "
        "link-counters.jsonl)")
