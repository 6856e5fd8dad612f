"""The sweep engine: every condition x trial of a scenario, each trial a `scenarios run` subprocess.

A condition is one (link profile, mode, one-way delay, loss); a latency or loss override is
written as a derived profile file in the out folder, so every trial's link is a file a person
can read and re-run by hand. Trials run in a pool of worker subprocesses; each one's folder is
``OUT/trials/<condition>/<seed>`` (the `run`'s own) and the sweep's bookkeeping sits beside it
(``<seed>.sweep.json`` with the command and, if it failed to run, why; ``<seed>.log``). Each
worker has its own key folder ``OUT/keys/worker-N`` (a link key serves one flight and one
ground at a time), its development key and link state made on first use and kept across trials.
Re-running with the same out folder skips trials whose summary.json is complete and was made by
the same command; a trial whose subprocess fails or times out is recorded as failed, never dropped.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Self

import typer
import yaml

from scenarios.scenario_file import (
    Scenario,
    format_fault_arg,
    operator_to_dict,
    trial_faults,
    trial_params,
    trial_world,
)
from scenarios.mission_params import STEP_PARAMS, format_param_arg
from shared import values
from shared.link_profile import load_profile, parse_profile

__all__ = [
    "OUTCOMES",
    "SUMMARY_KEYS",
    "Condition",
    "Trial",
    "cli",
    "derive_profile",
    "plan_conditions",
    "plan_trials",
    "run_sweep",
    "run_sweeps",
    "run_trial",
    "summary_complete",
    "write_report",
]

ROOT = Path(__file__).resolve().parents[1]
RUN_COMMAND = (sys.executable, "-m", "scenarios", "run")
SUMMARY_KEYS = (
    "run_id", "mission", "mode", "link", "seed", "faults", "outcome", "failure_reason",
    "help_requests", "operator_commands", "sim_time_s", "wall_time_s", "bytes_up", "bytes_down",
    "bytes_by_type", "recordings",
)
OUTCOMES = ("success", "success_with_help", "failed")
KILL_GRACE_S = 10.0


@dataclass(frozen=True)
class Condition:
    """One point of the sweep: a link profile file, the mode, and its nominal delay and loss."""

    name: str
    link: str
    profile_path: Path
    mode: str
    latency_s: float  # nominal one-way delay (mean of both directions)
    loss: float  # nominal loss probability (mean of both directions)
    scenario: str = ""  # the scenario file's name

    def as_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "condition": self.name, "link": self.link, "mode": self.mode,
                "latency_s": self.latency_s, "loss": self.loss, "profile": str(self.profile_path)}


@dataclass(frozen=True)
class Trial:
    """One run of the mission under one condition with one seed."""

    condition: Condition
    seed: int
    faults: tuple[str, ...]  # as --fault arguments
    run_dir: Path
    argv: tuple[str, ...]  # without the command prefix
    params: dict[str, Any] = field(default_factory=dict)  # the mission's params the trial's command gets

    @property
    def bookkeeping(self) -> Path:
        return self.run_dir.with_name(f"{self.run_dir.name}.sweep.json")

    @property
    def log(self) -> Path:
        return self.run_dir.with_name(f"{self.run_dir.name}.log")


def derive_profile(base: Path, dest: Path, *, latency_s: float | None, loss: float | None) -> Path:
    """Write ``base`` with its one-way delay and/or loss replaced in both directions, validated
    with shared.link_profile (everything else, jitter, bandwidth, outages, is kept)."""
    raw = yaml.safe_load(base.read_text()) or {}
    defaults = dict(raw.get("defaults") or {})
    overrides = {}
    if latency_s is not None:
        overrides["delay_s"] = float(latency_s)
    if loss is not None:
        overrides["loss"] = {"model": "independent", "p": float(loss)}
    defaults.update(overrides)
    raw["defaults"] = defaults
    for direction in ("up", "down"):
        own = dict(raw.get(direction) or {})
        for key in overrides:
            own.pop(key, None)
        raw[direction] = own
    parse_profile(raw, name=dest.stem, source=str(dest))  # refuse before writing anything
    dest.parent.mkdir(parents=True, exist_ok=True)
    header = f"# Derived by `scenarios sweep` from {base}: {', '.join(sorted(overrides))} replaced.\n"
    dest.write_text(header + yaml.safe_dump(raw, sort_keys=False))
    load_profile(dest)
    return dest


def _condition_name(link: str, mode: str, latency: float | None, loss: float | None) -> str:
    name = f"{Path(link).stem}-{mode}"
    if latency is not None:
        name += f"-d{latency:g}s"
    if loss is not None:
        name += f"-loss{loss:g}"
    return name


def plan_conditions(
    scenario: Scenario,
    out: Path,
    *,
    latencies: Sequence[float] | None = None,
    losses: Sequence[float] | None = None,
    modes: Sequence[str] | None = None,
) -> list[Condition]:
    """Every combination of the scenario's links, the modes and the delay/loss overrides."""
    conditions = []
    for link, base in zip(scenario.links, scenario.link_paths):
        for mode in modes or scenario.modes:
            for latency in latencies or [None]:
                for loss in losses or [None]:
                    name = _condition_name(link, mode, latency, loss)
                    path = base
                    if latency is not None or loss is not None:
                        stem = _condition_name(link, "profile", latency, loss)
                        path = derive_profile(base, out / "profiles" / f"{stem}.yaml",
                                              latency_s=latency, loss=loss)
                    profile = load_profile(path)
                    conditions.append(Condition(
                        name=name, link=Path(link).stem, profile_path=path.resolve(), mode=mode,
                        latency_s=round(profile.rtt_s / 2, 9), loss=round(profile.nominal_loss, 9),
                        scenario=scenario.name,
                    ))
    names = [c.name for c in conditions]
    if len(set(names)) != len(names):
        raise ValueError(f"two conditions share a name (repeated link, mode or value?): {names}")
    return conditions


def plan_trials(
    scenario: Scenario, conditions: Sequence[Condition], out: Path, operator_path: Path,
    seeds: Sequence[int],
) -> list[Trial]:
    """Trials ordered seed-major, so an interrupted sweep has covered every condition evenly.
    Each seed's world and mission params are drawn here (a draw that cannot be built, or params
    that do not fit it, refuse the sweep before any trial starts); the world is written to
    ``OUT/worlds/<seed>.json`` for the trials to take, the params go as ``--param`` (a teleop
    condition's only those its steps take)."""
    trials = []
    for seed in seeds:
        faults = tuple(format_fault_arg(n, p) for n, p in trial_faults(scenario, seed))
        world = trial_world(scenario, seed)
        params = trial_params(scenario, seed, world)
        world_path = None
        if world is not None:
            world_path = (out / "worlds" / f"{seed}.json").resolve()
            world_path.parent.mkdir(parents=True, exist_ok=True)
            world_path.write_text(json.dumps(world, indent=1))
        for cond in conditions:
            run_dir = (out / "trials" / cond.name / str(seed)).resolve()
            argv = [scenario.mission, "--link", str(cond.profile_path), "--seed", str(seed)]
            for fault in faults:
                argv += ["--fault", fault]
            sent = {k: v for k, v in params.items() if cond.mode == "supervisory" or k in STEP_PARAMS}
            for name, value in sent.items():
                argv += ["--param", format_param_arg(name, value)]
            if world_path is not None:
                argv += ["--world", str(world_path)]
            argv += ["--time-limit", f"{scenario.time_limit_s:g}", "--mode", cond.mode,
                     "--compute-scale", f"{scenario.compute_scale:g}",
                     "--operator", str(operator_path), "--out", str(run_dir), "--json"]
            trials.append(Trial(cond, seed, faults, run_dir, tuple(argv), sent))
    return trials


def summary_complete(trial: Trial) -> dict[str, Any] | None:
    """The trial's summary if it exists, has every contract key, a known outcome, was made by
    this same command and judged a trial that ran to its end (else None: the trial is to be run
    again; an interrupted one, or one that could not start, says nothing of the mission)."""
    try:
        summary = json.loads((trial.run_dir / "summary.json").read_text())
        book = json.loads(trial.bookkeeping.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or any(k not in summary for k in SUMMARY_KEYS):
        return None
    if summary["outcome"] not in OUTCOMES or book.get("argv") != list(trial.argv):
        return None
    if summary.get("interrupted") or summary.get("could_not_run"):
        return None
    return summary


def _row(trial: Trial, summary: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    row = {**trial.condition.as_dict(), "seed": trial.seed}
    row.update({k: v for k, v in summary.items() if k not in row})
    row.update(planned_faults=list(trial.faults), trial_dir=str(trial.run_dir), **extra)
    return row


def _failed_row(trial: Trial, scenario: Scenario, reason: str) -> dict[str, Any]:
    summary = {key: None for key in SUMMARY_KEYS}
    summary.update(mission=scenario.mission, faults=list(trial.faults), outcome="failed",
                   failure_reason=reason, recordings=[], params=dict(trial.params))
    return _row(trial, summary, {"sweep_error": True})


def _tail(path: Path, lines: int = 5) -> str:
    """The last lines of a trial's log, without rich's box drawing, for a one-line reason."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return ""
    text = re.sub(r"[\u2500-\u257f]+", " ", text)
    kept = [" ".join(line.split()) for line in text.splitlines()]
    return " | ".join([line for line in kept if line][-lines:])[-400:]


def _stop(proc: subprocess.Popen) -> None:
    """Stop the trial's process group (the run and the three processes it started) and wait
    until the whole group is gone: a flight still shutting down holds its key folder's lock, and
    the next trial given that folder could not start."""
    for sig, wait in ((signal.SIGTERM, KILL_GRACE_S), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            proc.poll()  # reap the run itself; its children are reaped by init
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.05)


def run_trial(
    trial: Trial, scenario: Scenario, *, command: Sequence[str] = RUN_COMMAND,
    timeout_s: float | None = None, live: set[subprocess.Popen] | None = None,
    keys: "queue.Queue[Path] | None" = None,
) -> dict[str, Any]:
    """Run one trial as a subprocess; always returns a row (failed with the reason if need be).

    ``keys``: key folders, one per worker (a link key serves one flight and one ground at a
    time): the trial takes one for its run (``--keys``) and gives it back."""
    keys_dir = keys.get() if keys is not None else None
    try:
        return _run_trial(trial, scenario, command=command, timeout_s=timeout_s, live=live,
                          extra=("--keys", str(keys_dir)) if keys_dir is not None else ())
    finally:
        if keys is not None:
            keys.put(keys_dir)


def _run_trial(trial: Trial, scenario: Scenario, *, command: Sequence[str], timeout_s: float | None,
               live: set[subprocess.Popen] | None, extra: Sequence[str]) -> dict[str, Any]:
    timeout_s = scenario.trial_timeout_s if timeout_s is None else timeout_s
    trial.run_dir.parent.mkdir(parents=True, exist_ok=True)
    if trial.run_dir.exists():  # an earlier, incomplete attempt: keep the last one for a look
        previous = trial.run_dir.with_name(f"{trial.run_dir.name}.prev")
        shutil.rmtree(previous, ignore_errors=True)
        trial.run_dir.rename(previous)
    book = {"argv": list(trial.argv), "command": list(command), "condition": trial.condition.name,
            "seed": trial.seed, "faults": list(trial.faults)}
    trial.bookkeeping.write_text(json.dumps(book, indent=1))
    started = time.monotonic()
    with trial.log.open("w") as log:
        proc = subprocess.Popen([*command, *trial.argv, *extra], cwd=ROOT, stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
        if live is not None:
            live.add(proc)
        try:
            code = proc.wait(timeout=timeout_s)
            reason = None if code == 0 else f"sweep: run exited with code {code}: {_tail(trial.log)}"
        except subprocess.TimeoutExpired:
            _stop(proc)
            reason = f"sweep: run timed out after {timeout_s:g} s of wall time"
        except BaseException:
            _stop(proc)
            raise
        finally:
            if live is not None:
                live.discard(proc)
    book["sweep_wall_s"] = round(time.monotonic() - started, 3)
    if reason is None:
        summary = summary_complete(trial)
        if summary is not None:
            trial.bookkeeping.write_text(json.dumps(book, indent=1))
            return _row(trial, summary, {"sweep_error": False})
        reason = "sweep: run exited 0 but wrote no complete summary.json"
    book["error"] = reason
    trial.bookkeeping.write_text(json.dumps(book, indent=1))
    return _failed_row(trial, scenario, reason)


def run_sweep(
    scenario: Scenario,
    out: Path,
    *,
    latencies: Sequence[float] | None = None,
    losses: Sequence[float] | None = None,
    modes: Sequence[str] | None = None,
    trials: int | None = None,
    seeds: Sequence[int] | None = None,
    workers: int = 2,
    command: Sequence[str] = RUN_COMMAND,
    timeout_s: float | None = None,
    on_progress: Callable[[int, int, int], None] | None = None,
    show_progress: bool = True,
) -> tuple[list[Condition], list[dict[str, Any]]]:
    """Run (or resume) a sweep; returns the conditions and one row per trial, in plan order.

    ``seeds`` picks the trials' seeds (e.g. the ones that draw a fault) instead of ``trials``
    consecutive ones from the scenario's seed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    conditions = plan_conditions(scenario, out, latencies=latencies, losses=losses, modes=modes)
    operator_path = (out / "operator.yaml").resolve()
    operator_path.write_text(yaml.safe_dump(operator_to_dict(scenario.operator), sort_keys=False))
    if seeds is None:
        n = scenario.trials if trials is None else trials
        seeds = [scenario.seed + i for i in range(n)]
    seeds = list(seeds)
    plan = plan_trials(scenario, conditions, out, operator_path, seeds)
    manifest = {"scenario": scenario.source, "name": scenario.name, "mission": scenario.mission,
                "seeds": seeds, "conditions": [c.as_dict() for c in conditions],
                "reference": scenario.reference}
    (out / "sweep.json").write_text(json.dumps(manifest, indent=1))

    rows: dict[int, dict[str, Any]] = {}
    todo = []
    for i, trial in enumerate(plan):
        summary = summary_complete(trial)
        if summary is not None:
            rows[i] = _row(trial, summary, {"sweep_error": False})
        else:
            todo.append(i)
    live: set[subprocess.Popen] = set()
    keys: queue.Queue[Path] = queue.Queue()
    for slot in range(max(1, workers)):
        keys.put((out / "keys" / f"worker-{slot}").resolve())
    pool = ThreadPoolExecutor(max_workers=max(1, workers))
    previous = _stop_on_sigterm()
    try:
        with _Progress(len(todo), len(plan) - len(todo), show_progress) as bar:
            futures = {pool.submit(run_trial, plan[i], scenario, command=command,
                                   timeout_s=timeout_s, live=live, keys=keys): i for i in todo}
            for future in as_completed(futures):
                i = futures[future]
                try:
                    rows[i] = future.result()
                except Exception as exc:  # noqa: BLE001 -- the sweep's own trouble (disk, permissions): record it
                    rows[i] = _failed_row(plan[i], scenario, f"sweep: {type(exc).__name__}: {exc}")
                bar.advance(rows[i]["outcome"])
                if on_progress is not None:
                    on_progress(bar.done, len(todo), len(plan) - len(todo))
    except BaseException:  # Ctrl-C or SIGTERM: trials run in their own sessions, so stop them here
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in list(live):
            _stop(proc)
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    pool.shutdown(wait=True)
    return conditions, [rows[i] for i in range(len(plan))]


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _stop_on_sigterm() -> Any:
    """A SIGTERM stops the sweep as Ctrl-C does (its running trials too); the previous handler,
    or None off the main thread (where no handler can be set)."""
    try:
        return signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:
        return None


class _Progress:
    """A rich progress bar with the time left, counting outcomes as trials finish."""

    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        self.total, self.skipped, self.done = total, skipped, 0
        self.counts = {o: 0 for o in OUTCOMES}
        self.progress = None
        if enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            self.progress = Progress(
                TextColumn("[bold]sweep[/] {task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(), transient=False,
            )

    def _text(self) -> str:
        c = self.counts
        return (f"{self.skipped} done earlier | ok {c['success']} help {c['success_with_help']}"
                f" failed {c['failed']}")

    def __enter__(self) -> Self:
        if self.progress is not None:
            self.progress.start()
            self.task = self.progress.add_task(self._text(), total=self.total)
        return self

    def advance(self, outcome: str) -> None:
        self.done += 1
        self.counts[outcome] = self.counts.get(outcome, 0) + 1
        if self.progress is not None:
            self.progress.update(self.task, advance=1, description=self._text())

    def __exit__(self, *exc: object) -> None:
        if self.progress is not None:
            self.progress.stop()


def run_sweeps(scenarios: Sequence[Scenario], out: Path, *, trials: int | None = None,
               seeds: Sequence[int] | None = None, **options: Any) -> list[dict[str, Any]]:
    """Several scenario files (a sweep over tasks), one after another, each into ``OUT/<name>``
    (one file: ``OUT`` itself) with :func:`run_sweep`'s ``options``; returns every file's rows.
    Every file's worlds and params are drawn first, so one that does not fit refuses the sweep
    before any trial runs."""
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise ValueError(f"two scenario files share a name: {names}")
    for scenario in scenarios:
        for seed in seeds if seeds is not None else range(scenario.seed, scenario.seed + (trials or scenario.trials)):
            trial_params(scenario, seed, trial_world(scenario, seed))
    rows: list[dict[str, Any]] = []
    for scenario in scenarios:
        where = Path(out) if len(scenarios) == 1 else Path(out) / scenario.name
        rows += run_sweep(scenario, where, trials=trials, seeds=seeds, **options)[1]
    return rows


def write_report(out: Path, title: str, rows: Sequence[dict[str, Any]],
                 reference: dict[str, Any] | None = None,
                 references: dict[str, dict[str, Any] | None] | None = None) -> list[str]:
    """results.md/.csv/.json and the plots; returns the files written (relative to ``out``).
    ``references``: each scenario file's reference figures, by its name (``reference``: for all)."""
    from scenarios.plots import write_plots
    from scenarios.results import condition_stats, write_results

    plots = write_plots(out, condition_stats(rows))
    write_results(out, rows, title=title, reference=reference, plots=plots, references=references)
    return ["results.md", "results.csv", "results.json", *plots]


def _floats(text: str | None, option: str, low: float, high: float) -> list[float] | None:
    if text is None:
        return None
    numbers = [values.number(values.from_text(item), option, low=low, high=high) for item in text.split(",")]
    if len(set(numbers)) != len(numbers):
        values.fail(option, f"a value is repeated in {text!r}")
    return numbers


def cli(
    files: list[Path] = typer.Argument(  # noqa: B008 -- typer declares options as defaults
        ..., help="scenario YAML files (e.g. scenarios/remove-ctb-paper.yaml); several: a sweep over tasks"),
    latency: str | None = typer.Option(
        None, "--latency", help="one-way delays in s, comma-separated (replace the profile's delay)"),
    loss: str | None = typer.Option(
        None, "--loss", help="loss probabilities, comma-separated (replace the profile's loss)"),
    trials: int | None = typer.Option(None, "--trials", min=1, help="trials per condition"),
    seed: int | None = typer.Option(None, "--seed", min=0, help="base seed (trial i uses BASE + i; default: the file's)"),
    workers: int = typer.Option(2, "--workers", min=1, help="trials run at once"),
    out: Path | None = typer.Option(  # noqa: B008
        None, "--out", help="results folder (default runs/sweeps/<scenario name>[+<name>...]; several files: "
        "one subfolder each); reuse it to resume"),
    mode: str | None = typer.Option(None, "--mode", help="supervisory, teleop or both, comma-separated"),
    trial_timeout: float | None = typer.Option(
        None, "--trial-timeout", min=1.0, help="wall-clock limit per trial, s (default from the file)"),
) -> None:
    """Run every condition x trial of each scenario file and write results.md, CSV, JSON and plots
    (the paper's table per task when the files are of several tasks, else per file)."""
    from scenarios.scenario_file import MODES, ScenarioError, load_scenario
    from shared.link_profile import ProfileError

    try:
        scenarios = [load_scenario(file) for file in files]
        latencies = _floats(latency, "--latency", 0.0, 1e5)
        losses = _floats(loss, "--loss", 0.0, 1.0)
        modes = None if mode is None else [values.choice(m.strip(), "--mode", MODES) for m in mode.split(",")]
        if seed is not None:
            scenarios = [replace(s, seed=seed) for s in scenarios]
        title = " + ".join(s.name for s in scenarios)
        out_dir = out or ROOT / "runs" / "sweeps" / title.replace(" + ", "+")
        rows = run_sweeps(scenarios, out_dir, latencies=latencies, losses=losses, modes=modes,
                          trials=trials, workers=workers, timeout_s=trial_timeout)
    except (ScenarioError, ProfileError, ValueError) as exc:
        typer.echo(f"scenarios sweep: {exc}", err=True)
        raise typer.Exit(2) from None
    written = write_report(out_dir, title, rows, references={s.name: s.reference for s in scenarios})
    from scenarios.results import condition_stats

    stats = condition_stats(rows)
    for s in stats:
        typer.echo(f"{s.group + ': ' if len({x.group for x in stats}) > 1 else ''}{s.condition}: {s.trials} trials, "
                   f"no help {s.share('success'):.0%}, help {s.share('success_with_help'):.0%}, "
                   f"failed {s.share('failed'):.0%}")
    typer.echo(f"wrote {', '.join(written)} in {out_dir}")
