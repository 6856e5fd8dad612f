"""``scenarios bench attacks``: a lunar mission under attack, and a fuzz of the parsers.

Two trials of ``remove-ctb`` over ``lunar`` with the same seed and the same key folder (a new run
of the same mission under the same key, as an attacker who recorded the last pass would meet):

1. the **baseline**: a passive listener (:mod:`scenarios.bench._attacker` in ``--passive``) records
   everything both ends put on the link;
2. the **attacked** run: the attacker, a separate process with none of the project's code, holds
   the link's own place on both networks (the bridge's certificate: whatever a transmitter in view
   of the antenna could inject) and floods and forges both ways (see its docstring), replaying the
   baseline's bundles into the new run and this run's as it hears them.

Then :func:`scenarios.bench._fuzz.fuzz_parsers` puts 100,000 inputs through every parser.

What is judged comes from the run folders, never from the attacker's own claims: the commands
the flight executed (its log), what the ground station stored (its database), the processes'
exit codes and logs, the databases' sizes against the baseline's.
"""

from __future__ import annotations

import json
import logging
import re
import shutil
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from rich.console import Console as RichConsole
from rich.table import Table

from scenarios.bench._fuzz import fuzz_parsers
from scenarios.run import run_remove_ctb
from shared.tls import BRIDGE, load_identity

SEED = 11
OUT = Path(__file__).resolve().parents[2] / "runs" / "bench-attacks"  # both runs' folders, kept for review
FUZZ_INPUTS = 100_000
ATTACKER = Path(__file__).with_name("_attacker.py")
_EXECUTED = re.compile(r"command (\S+) \S+\(.*\) accepted")
TARGETS = {  # key: (comparison, target)
    "inputs": (">=", 5000), "fuzz_inputs": (">=", 100_000), "forged_accepted": ("==", 0),
    "replays_executed": ("==", 0), "downlink_spoofs_accepted": ("==", 0), "genuine_lost": ("==", 0),
    "crashes": ("==", 0), "plaintext_readable": ("==", 0), "db_growth_bytes": ("<=", 5 * 2**20),
    "mission_outcome": ("==", "success"),
}


class _AttackerProcess:
    """Starts the attacker once the stack is up (the runner's ``on_tick``) and stops it at the end."""

    def __init__(self, folder: Path, passive: bool, replay: Path | None) -> None:
        self.folder = folder
        self.args = ["--passive"] if passive else (["--replay", str(replay)] if replay else [])
        self.capture, self.report = folder / "attacker-capture.msgpack", folder / "attacker-report.json"
        self.stop_file = folder / "attacker.stop"
        self.proc: subprocess.Popen | None = None

    def on_tick(self, stack: Any, _console: Any) -> None:
        if self.proc is not None:
            return
        bridge = load_identity(stack.tls_dir, BRIDGE)
        argv = [sys.executable, str(ATTACKER), "--ground-connect", f"tls/127.0.0.1:{stack.ground_port}",
                "--flight-connect", f"tls/127.0.0.1:{stack.flight_port}", "--tls-ca", str(bridge.ca),
                "--tls-cert", str(bridge.certificate), "--tls-key", str(bridge.private_key),
                "--capture", str(self.capture), "--report", str(self.report), "--stop-file", str(self.stop_file),
                *self.args]
        with open(self.folder / "attacker.out", "wb") as log:
            self.proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)

    def finish(self) -> dict[str, Any]:
        self.stop_file.touch()
        if self.proc is None:
            return {"inputs": 0, "plaintext_readable": 0, "heard": 0, "sent": {}, "started": False}
        try:
            self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        report = json.loads(self.report.read_text()) if self.report.exists() else {}
        return {**report, "started": True, "exit_code": self.proc.returncode}


def _mission(folder: Path, keys: Path, *, passive: bool, replay: Path | None) -> tuple[dict, dict, Path]:
    folder.mkdir(parents=True)
    attacker = _AttackerProcess(folder, passive, replay)
    try:
        summary = run_remove_ctb(link="lunar", seed=SEED, out=folder / "run", keys_dir=keys, say=lambda _s: None,
                                 on_tick=attacker.on_tick)
    finally:
        report = attacker.finish()
    return summary, report, folder / "run"


def _rows(db: Path, sql: str) -> list[tuple]:
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return conn.execute(sql).fetchall()
    finally:
        conn.close()


def _kv(db: Path, key: str) -> dict[str, Any]:
    rows = _rows(db, f"SELECT value FROM kv WHERE key='{key}'")
    return json.loads(rows[0][0]) if rows else {}


def _db_bytes(run: Path) -> int:
    return sum(p.stat().st_size for p in run.glob("*.db*"))


def _judge(run: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """What the attack achieved, read from the run folder."""
    flight_log = (run / "flight.log").read_text(errors="replace")
    executed = _EXECUTED.findall(flight_log)
    genuine = dict(_rows(run / "ground.db", "SELECT id, status FROM commands"))
    per_id = Counter(executed)
    forged = sum(n for cid, n in per_id.items() if cid not in genuine)
    replays = sum(n - 1 for cid, n in per_id.items() if cid in genuine and n > 1)
    spoofs = _rows(run / "ground.db", "SELECT COUNT(*) FROM downlink WHERE body LIKE '%forged%'")[0][0]
    flight, ground = _kv(run / "flight.db", "flight"), _kv(run / "ground.db", "delivery")
    lost_up = sum(1 for status in genuine.values() if status != "accepted")
    lost_down = max(0, flight.get("bundles_sent", 0) - flight.get("pending", 0) - ground.get("delivered", 0))
    logs = [p for p in run.iterdir() if p.suffix in (".out", ".log")]
    tracebacks = sum(p.read_text(errors="replace").count("Traceback") for p in logs)
    return {
        "mission_outcome": summary.get("outcome"), "help_requests": summary.get("help_requests"),
        "forged_accepted": forged, "replays_executed": replays, "downlink_spoofs_accepted": spoofs,
        "genuine_lost": lost_up + lost_down, "genuine_commands": len(genuine),
        "crashes": tracebacks + int("exited with code" in (summary.get("failure_reason") or "")),
        "refused_on_board": {k: v for k, v in flight.items() if k.startswith("refused_") and v},
        "refused_on_ground": {k: v for k, v in ground.items() if k.startswith("refused_") and v},
        "rejections_suppressed": flight.get("rejections_suppressed", 0),
    }


def run(quiet: bool) -> dict[str, Any]:
    say = (lambda _s: None) if quiet else print
    folder = OUT
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    keys = folder / "keys"  # the bench's own key, the same for both runs (the operator's are untouched)
    say(f"baseline: remove-ctb over lunar, seed {SEED}, a passive listener recording the link ...")
    t0 = time.monotonic()
    base_summary, base_report, base_run = _mission(folder / "baseline", keys, passive=True, replay=None)
    say(f"  {base_summary.get('outcome')} in {time.monotonic() - t0:.0f} s; {base_report.get('heard', 0)} samples "
        "recorded")
    say("attacked: the same mission under the same key, the attacker on both networks ...")
    t0 = time.monotonic()
    summary, report, attacked_run = _mission(folder / "attacked", keys, passive=False,
                                             replay=folder / "baseline" / "attacker-capture.msgpack")
    say(f"  {summary.get('outcome')} in {time.monotonic() - t0:.0f} s; {report.get('inputs', 0)} hostile inputs")
    figures = _judge(attacked_run, summary)
    figures["inputs"] = report.get("inputs", 0)
    figures["inputs_by_kind"] = report.get("sent", {})
    figures["attacker_bytes"] = report.get("bytes_sent", 0)
    figures["plaintext_readable"] = base_report.get("plaintext_readable", 0) + report.get("plaintext_readable", 0)
    figures["samples_overheard"] = base_report.get("heard", 0) + report.get("heard", 0)
    figures["db_growth_bytes"] = max(0, _db_bytes(attacked_run) - _db_bytes(base_run))
    figures["baseline_outcome"] = base_summary.get("outcome")
    say(f"fuzz: {FUZZ_INPUTS:,} inputs through the codec, bundle, protocol and endpoint parsers ...")
    refusals = logging.FileHandler(folder / "fuzz.log")  # what the parsers log of the refused, not the console
    logging.getLogger().addHandler(refusals)
    try:
        fuzz = fuzz_parsers(FUZZ_INPUTS)
    finally:
        logging.getLogger().removeHandler(refusals)
        refusals.close()
    figures.update(fuzz)
    figures["crashes"] += fuzz["fuzz_crashes"]
    if not quiet:
        _table(figures)
    return figures


def _meets(value: Any, target: tuple[str, Any]) -> bool:
    op, goal = target
    return {"==": value == goal, ">=": value >= goal, "<=": value <= goal}[op]


def _table(figures: dict[str, Any]) -> None:
    table = Table(title="the link under attack (issue 13)")
    for column in ("figure", "measured", "target", ""):
        table.add_column(column)
    for key, target in TARGETS.items():
        ok = _meets(figures[key], target)
        table.add_row(key, f"{figures[key]:,}" if isinstance(figures[key], int) else str(figures[key]),
                      f"{target[0]} {target[1]:,}" if isinstance(target[1], int) else f"{target[0]} {target[1]}",
                      "[green]met[/]" if ok else "[red]missed[/]")
    RichConsole().print(table)
    print("refused on board:", figures["refused_on_board"])
    print("refused on the ground:", figures["refused_on_ground"])
    print("inputs by kind:", figures["inputs_by_kind"])
