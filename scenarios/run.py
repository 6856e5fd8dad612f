"""The main job: start the three processes of one trial, play the operator, judge, summarise.

:class:`Stack` starts ``flight`` (the clock master; with ``sim`` the simulated robot and the
autonomy), ``ground station`` and ``link-emulator`` as processes on free loopback ports in a
fresh run folder, with one SharedClock whose rate makes the profile's round trip last about
:data:`TARGET_RTT_WALL_S` of wall time, and stops them by PID. :func:`run_ping` is the ``ping``
mission: one command through the ground Console, its acknowledgement and its ``pong``, the
measured round trip against the profile's. :func:`run_remove_ctb` is the main job: the one
command ``remove-ctb`` or ``inspect-rack`` (or, in teleop mode, remove-ctb's steps one by one, :mod:`scenarios.teleop`), the
scripted operator answering help requests, the judge on the world's truth, the summary.
"""

from __future__ import annotations

import io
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

import yaml

from rich.console import Console as RichConsole

from ground.console import Console
from ground.inspection import inspection_table
from scenarios.crash import FlightCrash, refuse_in_teleop
from scenarios.scenario_file import TASKS
from shared.auth import DEFAULT_KEYS_DIR, generate_key, load_keys, rotate_key
from shared.clock import SharedClock
from shared.link_profile import LINKS_DIR, LinkProfile, load_profile
from shared.seal import SealSetupError, link_key
from shared.seal_state import SIDES, epoch_used, state_problem
from shared.tls import ensure_pki

__all__ = ["Stack", "run_ping", "run_remove_ctb", "trial_setup", "default_world", "free_port", "clock_rate_for",
           "new_run_dir", "TARGET_RTT_WALL_S", "RunInterrupted"]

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


# a process's start-up (imports, its router, a restored world) on a loaded machine takes tens of s
START_WALL_S = 90.0


def _wait(predicate, wall_s: float, what: str, procs: dict[str, subprocess.Popen] | None = None,
          log_dir: Path | None = None) -> None:
    """Until ``predicate()``; a process that exits meanwhile fails it with the last line it
    printed (``log_dir/<name>.out``: e.g. the world it could not build)."""
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        if predicate():
            return
        for name, p in (procs or {}).items():
            if p.poll() is not None:
                said = _last_line(log_dir / f"{name}.out") if log_dir is not None else ""
                raise RuntimeError(f"{name} exited with code {p.returncode} while waiting for {what}"
                                   + (f": {said}" if said else ""))
        time.sleep(0.02)
    raise RuntimeError(f"timed out after {wall_s:g} s waiting for {what}")


def _last_line(path: Path) -> str:
    try:
        lines = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return lines[-1][-300:] if lines else ""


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
    sim: bool = False  # flight runs the simulated robot and the autonomy
    faults: list[dict[str, Any]] = field(default_factory=list)  # [{"name", "params"}] for the sim host
    world: dict[str, Any] | None = None  # the drawn world for the sim host (None: the nominal world)
    run_id: str | None = None  # both recordings' id (default: the run folder's name)
    compute_scale: float = 1.0  # the flight computer's slowness (flight --compute-scale)
    tls_dir: Path | None = None  # the CA and the three certificates (default: keys_dir/tls, made on first use)
    ground_port: int = field(default_factory=free_port)
    flight_port: int = field(default_factory=free_port)
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    started: dict[str, float] = field(default_factory=dict)  # wall (monotonic) of each process's last start

    def __post_init__(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.link = load_profile(self.profile)
        self.rate = self.rate or clock_rate_for(self.link)
        self.clock_path = self.run_dir / "clock.bin"
        if not self.clock_path.exists():
            SharedClock.create(self.clock_path, rate=self.rate, start=0.0)
        self.clock = SharedClock(self.clock_path)
        self.run_id = self.run_id or self.run_dir.resolve().name
        self.tls_dir = Path(self.tls_dir or Path(self.keys_dir) / "tls")
        self.made_tls = ensure_pki(self.tls_dir)
        self.faults_path = self.run_dir / "faults.json"
        self.world_path = self.run_dir / "world.json"
        if self.sim:
            self.faults_path.write_text(json.dumps(self.faults))
            if self.world is not None:
                self.world_path.write_text(json.dumps(self.world, indent=1))

    # ------------------------------------------------------------ processes
    def argv(self, name: str) -> list[str]:
        py, clock, tls = sys.executable, str(self.clock_path), str(self.tls_dir)
        if name == "flight":
            argv = [py, "-m", "flight", "--listen", f"tls/127.0.0.1:{self.flight_port}", "--run-dir", str(self.run_dir),
                    "--clock", clock, "--clock-master", "--profile", self.profile, "--keys", str(self.keys_dir),
                    "--tls", tls]
            if self.sim:
                argv += ["--sim", "--seed", str(self.seed), "--faults", str(self.faults_path), "--run-id", self.run_id,
                         "--compute-scale", repr(float(self.compute_scale))]
                if self.world is not None:
                    argv += ["--world", str(self.world_path)]
            return argv
        if name == "ground":
            return [py, "-m", "ground", "station", "--listen", f"tls/127.0.0.1:{self.ground_port}",
                    "--run-dir", str(self.run_dir), "--clock", clock, "--profile", self.profile,
                    "--run-id", str(self.run_id), "--tls", tls, "--keys", str(self.keys_dir)]
        if name == "link-emulator":
            return [py, "-m", "link_emulator", "--profile", self.profile,
                    "--ground-connect", f"tls/127.0.0.1:{self.ground_port}",
                    "--flight-connect", f"tls/127.0.0.1:{self.flight_port}", "--tls", tls,
                    "--clock", clock, "--seed", str(self.seed), "--log-dir", str(self.run_dir)]
        raise KeyError(name)

    def start(self, name: str) -> subprocess.Popen:
        with open(self.run_dir / f"{name}.out", "ab") as log:
            proc = subprocess.Popen(self.argv(name), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL,
                                    env={"MUJOCO_GL": "egl", **os.environ, "PYTHONUNBUFFERED": "1"})
        self.procs[name] = proc
        self.started[name] = time.monotonic()
        return proc

    def start_ends(self, wall_s: float = START_WALL_S) -> None:
        """Flight and ground station, listening."""
        self.start("flight")
        self.start("ground")
        # each records its transport once its router listens (never probe a TLS port with a bare
        # connect: zenoh's TLS listener stalls 100 ms after each failed handshake)
        _wait(lambda: all(_kv(self.run_dir / f"{side}.db", "transport") is not None for side in ("flight", "ground")),
              wall_s, "flight and ground to listen", self.procs, self.run_dir)

    def start_link(self, wall_s: float = START_WALL_S) -> None:
        """The emulator, and wait until both ends see its subscribers (nothing sent is lost
        to a half-open bridge)."""
        self.start("link-emulator")
        _wait(self.link_present, wall_s, "the link emulator to join both networks", self.procs,
              self.run_dir)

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
    def link_counters(self, until: float | None = None) -> dict[str, Any] | None:
        """The emulator's last counters line (its final one once it has stopped); with
        ``until``, its last line at or before that mission time."""
        path = self.run_dir / "link-counters.jsonl"
        if not path.exists():
            return None
        rows = [json.loads(line) for line in path.read_text().strip().splitlines() if line]
        if until is not None:
            rows = [r for r in rows if float(r.get("mission_time", 0.0)) <= until]
        return rows[-1] if rows else None

    def transport(self) -> dict[str, Any]:
        """What the two networks' sessions were opened with (each router records its own)."""
        sides = [_kv(self.run_dir / f"{side}.db", "transport") or {} for side in ("flight", "ground")]
        return {"tls": all(s.get("tls") and s.get("mtls") for s in sides),
                "access_control": all(s.get("access_control") for s in sides),
                "routers": sum(s.get("mode") == "router" for s in sides)}


def ensure_key(keys_dir: Path = DEFAULT_KEYS_DIR, say=print) -> None:
    """The demo's development key: made once, and the operator is told (two runs may race to
    make it: the one that loses uses the winner's). Then the link's key must be usable by both
    sides: when a side's link state is missing or lost (or the key predates epochs), a new
    epoch is set up (``ground keys rotate``), and whatever was sealed before is refused. Where
    that cannot be done (the key is in use), the flight or the station says why as it starts."""
    if not (keys_dir.is_dir() and load_keys(keys_dir)):
        try:
            key, path = generate_key(keys_dir, "dev")
            say(f"no operator key found: generated a DEVELOPMENT key {key.key_id!r} at {path} "
                "(use `ground keys generate` for a real one)")
        except FileExistsError:
            pass
    try:
        key = link_key(keys_dir)
        problems = [p for p in (state_problem(keys_dir, key, side) for side in SIDES) if p]
        if problems:
            new = rotate_key(keys_dir, key.key_id)
            say(f"{problems[0]}\nset up epoch {new.epoch} of the link key {key.key_id!r}: "
                "everything sealed under an earlier epoch is refused")
        elif any(epoch_used(keys_dir, key, side) for side in SIDES):
            rotate_key(keys_dir, key.key_id)  # a new run is a new link session: nothing of the last is taken
    except (SealSetupError, ValueError) as exc:
        say(f"the link's key: {exc}")


def say_tls(stack: Stack, say=print) -> None:
    """Tell the operator when the trial made the TLS certificates, as for the development key."""
    if stack.made_tls:
        say(f"no TLS certificates found: made a DEVELOPMENT CA and certificates for flight, ground and the link "
            f"emulator in {stack.tls_dir} (use `ground keys tls` for a deployment)")


class RunInterrupted(Exception):
    """SIGTERM/SIGINT during a trial: the three processes are stopped, the summary says so."""


def _raise_interrupted(signum: int, frame: object) -> None:
    raise RunInterrupted(f"stopped by signal {signum}")


def run_folder(mission: str, out: Path | None) -> tuple[str, Path]:
    if out is None:
        return new_run_dir(mission)
    run_dir = Path(out)
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir.name, run_dir


def base_summary(run_id: str, mission: str, mode: str, profile: LinkProfile, seed: int, faults: list[str],
                 run_dir: Path, rate: float) -> dict[str, Any]:
    """Every key of the contract's summary.json, not yet filled in."""
    return {
        "run_id": run_id, "mission": mission, "mode": mode, "link": profile.name, "seed": seed,
        "faults": list(faults), "outcome": "failed", "failure_reason": None, "help_requests": 0,
        "operator_commands": 0, "sim_time_s": None, "wall_time_s": None, "bytes_up": None, "bytes_down": None,
        "bytes_by_type": {"up": {}, "down": {}}, "recordings": [], "clock_rate": rate,
        "rtt_profile_s": profile.rtt_s, "logs": str(run_dir),
    }


def finish_summary(summary: dict[str, Any], stack: "Stack", wall0: float, *, verify: bool = False) -> dict[str, Any]:
    """Link bytes (the emulator's counters), bytes per message type (the station's records),
    recordings, wall time; written to summary.json."""
    run_dir = stack.run_dir
    counters = stack.link_counters()
    if counters:
        summary["bytes_up"] = counters["up"]["bytes_sent"]
        summary["bytes_down"] = counters["down"]["bytes_sent"]
        summary["messages_up"] = counters["up"]["sent"]
        summary["messages_down"] = counters["down"]["sent"]
        summary["task_bytes_up"], summary["task_bytes_down"] = summary["bytes_up"], summary["bytes_down"]
        setup = summary.get("setup") or {}
        before = stack.link_counters(until=setup["ended_at"]) if setup.get("ended_at") is not None else None
        if before is not None:  # the task's own bytes: the setup command's taken off
            setup["bytes_up"], setup["bytes_down"] = before["up"]["bytes_sent"], before["down"]["bytes_sent"]
            summary["task_bytes_up"] -= setup["bytes_up"]
            summary["task_bytes_down"] -= setup["bytes_down"]
    summary["bytes_by_type"] = _bytes_by_type(run_dir)
    if counters:  # bundle framing, acknowledgements, redundant copies and retransmissions
        summary["link_overhead_bytes"] = {
            d: summary[f"bytes_{d}"] - sum(summary["bytes_by_type"][d].values()) for d in ("up", "down")}
    summary.update(_ground_counts(run_dir))
    summary["transport"] = stack.transport()
    summary["link_refusals"] = link_refusals(run_dir)
    recordings = sorted(str(p) for p in run_dir.glob("*.rrd"))
    summary["recordings"] = recordings
    if verify and recordings:
        summary["recordings_verified"] = verify_recordings([Path(r) for r in recordings])
    summary["wall_time_s"] = time.monotonic() - wall0
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary


def link_refusals(run_dir: Path) -> dict[str, dict[str, int]]:
    """What each end refused from the link (its delivery figures' ``refused_*``; the flight's
    also ``rejections_suppressed``): ``{"flight": {reason: n}, "ground": {...}}``."""
    out: dict[str, dict[str, int]] = {}
    for side, db, key in (("flight", "flight.db", "flight"), ("ground", "ground.db", "delivery")):
        stats = _kv(run_dir / db, key) or {}
        out[side] = {k.removeprefix("refused_"): v for k, v in stats.items() if k.startswith("refused_")}
        if "rejections_suppressed" in stats:
            out[side]["rejections_suppressed"] = stats["rejections_suppressed"]
    return out


def verify_recordings(paths: list[Path]) -> dict[str, str]:
    """``rerun rrd verify`` of each file: "ok" or its complaint."""
    exe = Path(sys.executable).with_name("rerun")
    out = {}
    for path in paths:
        try:
            res = subprocess.run([str(exe), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
            out[path.name] = "ok" if res.returncode == 0 else (res.stderr or res.stdout).strip()[-300:]
        except (OSError, subprocess.TimeoutExpired) as exc:
            out[path.name] = f"could not verify: {exc}"
    return out


def run_remove_ctb(*, link: str = "lunar", seed: int = 0, faults: list[str] | None = None, world: Path | None = None,
                   time_limit: float | None = None, mode: str = "supervisory", operator: Path | None = None,
                   out: Path | None = None, keys_dir: Path = DEFAULT_KEYS_DIR, say=print,
                   wall_limit_s: float | None = None, on_tick=None, clock_rate: float | None = None,
                   compute_scale: float = 1.0, mission_params: dict[str, Any] | None = None,
                   mission: str = "remove-ctb") -> dict[str, Any]:
    """The main job: one trial of remove-ctb (or of ``mission``: ``inspect-rack``, supervisory
    only); returns the summary (also in summary.json).

    ``mission_params``: the mission's params by name, as a scenario file's ``params:`` gives them
    (fixed, drawn with ``seed``, or ``$world.<field>``); those not given come from the task's own
    file (:data:`scenarios.mission_params.TASK_FILES`), else the Block's defaults. Checked before
    anything starts (:func:`trial_setup`); teleop mode takes only the steps' ``slot``. The summary's
    ``params`` are the ones the command was sent with.

    ``clock_rate``: mission seconds per wall second (default: the link's round trip lasts
    TARGET_RTT_WALL_S of wall time). Every wall millisecond of scheduling noise is ``clock_rate``
    mission milliseconds, so timing checks choose a slower clock.

    ``compute_scale``: how many times this machine's CPU time the flight computer's planning, IK
    and perception take (mission time; 1 = this machine).

    ``world``: a world file (:mod:`scenarios.world_draw`), drawn with ``seed``; default: the
    nominal world. ``time_limit`` is in mission seconds from the start of the task on board (default 300);
    ``on_tick(stack, console)`` is called on every turn of the runner's wait loop (tests use it to
    kill and restart flight mid-task; a ``flight_crash`` fault does it from the same loop)."""
    from scenarios.mission import supervise
    from flight.robot.sim.fault_catalogue import FAULTS, Applies
    from flight.robot.sim.world_spec import WorldSpec
    from scenarios.scenario_file import OperatorModel, load_operator, parse_fault_arg
    from scenarios.teleop import teleoperate
    from scenarios.world_draw import load_world_file

    if mode not in ("supervisory", "teleop"):
        raise ValueError(f"mode must be supervisory or teleop, not {mode!r}")
    if mission not in TASKS or (mission != "remove-ctb" and mode != "supervisory"):
        raise ValueError(f"mission must be one of {', '.join(TASKS)} (only remove-ctb is teleoperated), "
                         f"not {mission!r} in {mode}")
    fault_specs = [parse_fault_arg(f) for f in faults or []]  # ScenarioError before anything starts
    refuse_in_teleop(fault_specs, mode)
    model = load_operator(operator) if operator else OperatorModel()
    drawn, params = trial_setup(mission, world, seed, mission_params, mode)  # refused before anything starts
    limit = float(time_limit) if time_limit else 300.0
    wall0 = time.monotonic()
    run_id, run_dir = run_folder(mission, out)
    ensure_key(keys_dir, say)
    outages = [p for n, p in fault_specs if FAULTS[n].applies is Applies.LINK]
    if outages:  # the link emulator carries them: a profile of this run with the windows added
        link = str(with_outages(link, outages, run_dir))
    stack = Stack(run_dir, link, seed=seed, keys_dir=keys_dir, sim=True, run_id=run_id, rate=clock_rate,
                  compute_scale=compute_scale, world=drawn,
                  faults=[{"name": n, "params": p} for n, p in fault_specs if FAULTS[n].applies.by_sim_host])
    crashes = [FlightCrash(run_dir, say=say, **p) for n, p in fault_specs if FAULTS[n].applies is Applies.RUNNER]
    if crashes:
        on_tick = _with_crashes(crashes, on_tick)
    summary = base_summary(run_id, mission, mode, stack.link, seed, list(faults or []), run_dir, stack.rate)
    say_tls(stack, say)
    summary.update(time_limit_s=limit, operator_model=str(operator) if operator else "default",
                   compute_scale=compute_scale,
                   world=drawn if drawn is not None else WorldSpec().to_dict(), world_file=str(world) if world else None,
                   params=params)
    say(f"run {run_id}: {mission} ({mode}) over {stack.link.name} (RTT {stack.link.rtt_s:.2f} s), seed {seed}, "
        f"faults {faults or 'none'}, clock x{stack.rate:.1f}, in {run_dir}")
    previous = {sig: signal.signal(sig, _raise_interrupted) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        with stack:
            stack.start_all()
            console = Console(run_dir, keys_dir=keys_dir, clock=stack.clock)
            try:
                if mode == "supervisory":
                    summary.update(supervise(stack, console, model, time_limit=limit, seed=seed, say=say,
                                             wall_limit_s=wall_limit_s, on_tick=on_tick, params=params,
                                             mission=mission))
                else:
                    summary.update(teleoperate(stack, console, model, time_limit=limit, seed=seed, say=say,
                                               wall_limit_s=wall_limit_s, on_tick=on_tick, slot=params.get("slot")))
            finally:
                console.close()
    except RuntimeError as exc:
        summary["failure_reason"] = f"could not run: {exc}"
        summary["could_not_run"] = True
    except RunInterrupted as exc:
        summary["failure_reason"] = f"interrupted: {exc}"
        summary["interrupted"] = True
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if crashes:
        summary["flight_crashes"] = [c.figures() for c in crashes]
    return finish_summary(summary, stack, wall0, verify=True)


def default_world(mission: str, seed: int) -> dict[str, Any] | None:
    """A trial's world without ``--world``: drawn with ``seed`` from the task's own file's
    (:data:`~scenarios.mission_params.TASK_FILES`; remove-ctb's is the nominal world: None)."""
    from scenarios.mission_params import TASK_FILES
    from scenarios.scenario_file import load_scenario, trial_world

    return trial_world(load_scenario(TASK_FILES[mission]), seed) if mission in TASK_FILES else None


def trial_setup(mission: str, world: Path | None, seed: int, given: dict[str, Any] | None,
                mode: str = "supervisory") -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """One trial's world (``world`` drawn with ``seed``, else :func:`default_world`) and the
    params its command gets (:func:`scenarios.mission_params.draw_params`: ``given`` over the
    task file's); WorldError, FieldError (``--param NAME``) or ScenarioError (naming the world
    file, or the task's, and the field) before anything starts."""
    from scenarios.mission_params import STEP_PARAMS, TASK_FILES, draw_params, parse_params
    from scenarios.scenario_file import ScenarioError
    from scenarios.world_draw import load_world_file
    from shared import values
    from shared.errors import in_file

    drawn = load_world_file(world, seed) if world else default_world(mission, seed)
    section = parse_params(given or {}, mission, prefix="--param ")
    with in_file(str(world or TASK_FILES[mission]), ScenarioError):
        params = draw_params(section, mission, drawn, seed)
    if mode != "supervisory":
        for name in params:
            if name not in STEP_PARAMS and name in (given or {}):
                values.fail(f"--param {name}", f"teleop steps take only {', '.join(STEP_PARAMS)}")
        params = {k: v for k, v in params.items() if k in STEP_PARAMS}
    return drawn, params


def _with_crashes(crashes: list[FlightCrash], on_tick: Any) -> Any:
    """The runner's per-turn hook with the trial's flight crashes polled first."""
    def tick(stack: Stack, console: Console) -> None:
        for crash in crashes:
            crash.poll(stack)
        if on_tick is not None:
            on_tick(stack, console)
    return tick


def with_outages(link: str, outages: list[dict[str, Any]], run_dir: Path) -> Path:
    """The profile ``link`` (a name in ops/links or a file) with loss-of-signal windows added in
    both directions, written into the run folder under the profile's own name, validated.

    ``start_s`` counts from the first message going up, the command, so a fault lands at the
    same point of the mission at any clock rate (from the emulator's start it would fall hours
    before the command at x1338, while the processes start). The profile's own windows, if it
    has any, then count from there too."""
    source = Path(link) if ("/" in link or link.endswith((".yaml", ".yml"))) else LINKS_DIR / f"{link}.yaml"
    dest = Path(run_dir) / f"{source.stem}.yaml"
    raw = yaml.safe_load(source.read_text()) or {}
    windows = [{"start_s": float(o["start_s"]), "duration_s": float(o["duration_s"])} for o in outages]
    for section in ("defaults", "up", "down"):
        own = dict(raw.get(section) or {})
        if section == "defaults" or "outages" in own:
            own["outages"] = [*(own.get("outages") or []), *windows]
        raw[section] = own
    raw["outages_from"] = "first_uplink"
    dest.write_text(f"# {source} with the trial's link outages added\n" + yaml.safe_dump(raw, sort_keys=False))
    load_profile(dest)  # refuses a broken result (ProfileError) before anything starts
    return dest


def run_ping(*, link: str = "lunar", seed: int = 0, out: Path | None = None, time_limit: float | None = None,
             keys_dir: Path = DEFAULT_KEYS_DIR, say=print) -> dict[str, Any]:
    """The ``ping`` mission; returns the summary (also written to ``summary.json``)."""
    wall0 = time.monotonic()
    run_id, run_dir = run_folder("ping", out)
    ensure_key(keys_dir, say)
    stack = Stack(run_dir, link, seed=seed, keys_dir=keys_dir, run_id=run_id)
    profile = stack.link
    say_tls(stack, say)
    wait_wall = 30.0 + 10 * profile.rtt_s / stack.rate + (time_limit or 0.0) / stack.rate
    say(f"run {run_id}: ping over {profile.name} (RTT {profile.rtt_s:.2f} s), clock x{stack.rate:.1f}, in {run_dir}")
    summary = base_summary(run_id, "ping", "supervisory", profile, seed, [], run_dir, stack.rate)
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
    return finish_summary(summary, stack, wall0)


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


def _ground_counts(run_dir: Path) -> dict[str, int]:
    """:func:`scenarios.mission.ground_counts` from the station's database (also when the trial
    was interrupted)."""
    db = run_dir / "ground.db"
    if not db.exists():
        return {}
    from scenarios.mission import ground_counts

    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1.0)
    try:
        return ground_counts(conn)
    except sqlite3.Error:
        return {}
    finally:
        conn.close()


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
    if summary["mission"] != "ping":
        final = summary.get("final_report") or {}
        say(f"mode {summary['mode']}, link {summary['link']}, seed {summary['seed']}, faults {summary['faults'] or 'none'}"
            + (f", params {' '.join(f'{k}={v}' for k, v in summary['params'].items())}" if summary.get("params") else ""))
        say(f"flight's final report: {final.get('outcome', 'none')}"
            + (f", task time on board {summary['task_time_s']:.1f} s" if summary.get("task_time_s") is not None else "")
            + (f", seen on the ground {summary['final_delay_s']:.2f} s after" if summary.get("final_delay_s") is not None else ""))
        if summary.get("robot_time_s") is not None:
            say(f"the robot's time: {summary['robot_time_s']:.1f} s working"
                + (f" ({summary['moving_s']:.1f} s moving, {summary['compute_s']:.1f} s computing"
                   f" at x{summary.get('compute_scale', 1):g})" if summary.get("compute_s") is not None else "")
                + (f"; {summary['added_time_s']:.1f} s waiting for the link and the operator"
                   if summary.get("added_time_s") is not None else ""))
        say(f"operator commands sent: {summary['operator_commands']}; help requests: {summary['help_requests']}"
            + (f"; self-recoveries: {summary['recoveries']}" if summary.get("recoveries") else ""))
        inspection = inspection_table(final.get("figures") or {})
        if inspection is not None:
            text = RichConsole(file=io.StringIO(), width=110)
            text.print(inspection)
            say(text.file.getvalue().rstrip())
        for d in summary.get("operator_decisions") or []:
            say(f"  {d['request']} {d['element']}: {d['reason']} -> {d['action']} {d['params'] or ''} "
                f"(after {d['waited_s']:.1f} s)")
    sim = summary.get("sim_time_s")
    say(f"simulated (mission) time {sim:.1f} s, wall time {summary['wall_time_s']:.1f} s" if sim is not None
        else f"simulated time unknown, wall time {summary['wall_time_s']:.1f} s")
    overhead = summary.get("link_overhead_bytes") or {}
    transport = summary.get("transport") or {}
    say(f"zenoh networks: {transport.get('routers', 0)} routers, TLS with client certificates "
        f"{'on' if transport.get('tls') else 'OFF'}, access control {'on' if transport.get('access_control') else 'OFF'}")
    say(f"bytes on the link (emulator): up {summary['bytes_up']}, down {summary['bytes_down']}"
        + (f" (of which link overhead: up {overhead['up']}, down {overhead['down']})" if overhead else ""))
    for direction in ("up", "down"):
        by = summary["bytes_by_type"].get(direction) or {}
        if by:
            say(f"  {direction} by message type: " + ", ".join(f"{k} {v}" for k, v in sorted(by.items(), key=lambda kv: -kv[1])))
    if summary.get("recordings"):
        verified = summary.get("recordings_verified") or {}
        say("recordings: " + ", ".join(f"{r} ({verified.get(Path(r).name, 'not verified')})" for r in summary["recordings"]))
        say(f"review: ground review {summary['logs']}")
    say(f"logs and databases: {summary['logs']} (summary.json, flight.log, ground.log, link-emulator.out, "
        "link-counters.jsonl)")
