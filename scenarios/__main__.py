"""`scenarios`: the main job (`run`), benchmarks (`bench NAME`), latency sweeps (`sweep`) and a
finished trial replayed in-process (`replay`)."""

from __future__ import annotations

import importlib
import json
import pkgutil
from pathlib import Path

import typer

import scenarios.bench
from flight.compute import MAX_COMPUTE_SCALE
from shared.auth import DEFAULT_KEYS_DIR

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)


def _bench_names() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(scenarios.bench.__path__) if not m.name.startswith("_"))


@app.command()
def bench(
    name: str = typer.Argument(..., help="benchmark to run: " + ", ".join(_bench_names())),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Run one benchmark and print its figures."""
    if name not in _bench_names():
        typer.echo(f"unknown benchmark {name!r}; known: {', '.join(_bench_names())}", err=True)
        raise typer.Exit(2)
    module = importlib.import_module(f"scenarios.bench.{name}")
    figures = module.run(quiet=as_json)
    if as_json:
        typer.echo(json.dumps(figures))


@app.command()
def run(
    mission: str = typer.Argument(..., help="mission: ping (issue 2), remove-ctb (issue 7), inspect-rack, stow-ctb, "
                                                 "transfer-ctb (issue 14)"),
    link: str = typer.Option("lunar", "--link", help="link profile name or file"),
    seed: int = typer.Option(0, "--seed", help="seed of the link emulator, the world and the operator model"),
    fault: list[str] = typer.Option(None, "--fault", help="NAME[:key=value,...] (remove-ctb; repeatable)"),
    param: list[str] = typer.Option(None, "--param", help="NAME=VALUE: a param of the mission's Block, or "
                                    "NAME=$world.bag.slot (repeatable; default: the task's scenario file's params)"),
    world: Path = typer.Option(None, "--world", help="world file, YAML or JSON, a scenario's world: section "
                               "(remove-ctb; drawn with --seed; default: the nominal world)"),
    time_limit: float = typer.Option(None, "--time-limit", help="mission seconds the task may take (default 300)"),
    mode: str = typer.Option("supervisory", "--mode", help="supervisory | teleop"),
    operator: Path = typer.Option(None, "--operator", help="scripted operator file (remove-ctb)"),
    out: Path = typer.Option(None, "--out", help="run folder (default runs/<run-id>)"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as one JSON object"),
    compute_scale: float = typer.Option(1.0, "--compute-scale", min=0.0, max=MAX_COMPUTE_SCALE,
                                        help="the flight computer's slowness: planning, IK and perception cost "
                                             "this many times their CPU time here (remove-ctb)"),
    keys_dir: Path = typer.Option(DEFAULT_KEYS_DIR, "--keys", help="key folder of both ends (a development key "
                                  "and its link epoch are set up there on first use)"),
) -> None:
    """Run one trial of a mission with the three processes, and summarise it."""
    from scenarios.mission_params import parse_param_arg
    from scenarios.run import print_summary, run_ping, run_remove_ctb, trial_setup
    from flight.robot.sim.world_spec import WorldError
    from scenarios.crash import refuse_in_teleop
    from scenarios.scenario_file import MISSIONS, MODES, ScenarioError, load_operator, parse_fault_arg
    from shared import values
    from shared.errors import FieldError
    from shared.link_profile import load_profile

    try:
        values.choice(mission, "mission", MISSIONS)
        if mission not in ("ping", "remove-ctb") and mode != "supervisory":
            values.fail("--mode", f"{mission} runs only in supervisory mode (one command)")
        values.choice(mode, "--mode", MODES)
        if time_limit is not None:
            values.number(time_limit, "--time-limit", low=0.0, open_low=True, unit="s (mission time)")
        load_profile(link)
    except FieldError as exc:
        typer.echo(f"scenarios run: {exc}", err=True)
        raise typer.Exit(2) from exc
    say = (lambda text: typer.echo(text, err=True)) if as_json else typer.echo
    if mission == "ping":
        if fault or world or param or mode != "supervisory":
            typer.echo("the ping mission takes no --fault, --world or --param and runs only in supervisory mode", err=True)
            raise typer.Exit(2)
        summary = run_ping(link=link, seed=seed, out=out, time_limit=time_limit, keys_dir=keys_dir, say=say)
    else:
        try:
            refuse_in_teleop([parse_fault_arg(f) for f in fault or []], mode)
            if operator is not None:
                load_operator(operator)
            given = dict(parse_param_arg(p, mission) for p in param or [])
            trial_setup(mission, world, seed, given, mode)  # the world and the params fit
        except (ScenarioError, WorldError, FieldError) as exc:
            typer.echo(f"scenarios run: {exc}", err=True)
            raise typer.Exit(2) from exc
        summary = run_remove_ctb(link=link, seed=seed, faults=list(fault or []), world=world, time_limit=time_limit,
                                 mode=mode, operator=operator, out=out, say=say, compute_scale=compute_scale,
                                 keys_dir=keys_dir, mission=mission, mission_params=given)
    if as_json:
        typer.echo(json.dumps(summary, default=str))
    else:
        print_summary(summary, say)
    if summary.get("could_not_run") or summary.get("interrupted"):
        raise typer.Exit(1)


@app.command()
def replay(
    trial: Path = typer.Argument(..., help="a finished trial's folder (its summary.json, world.json, faults.json)"),
    out: Path = typer.Option(..., "--out", help="a fresh folder for the replay's flight store and world state"),
    max_s: float = typer.Option(400.0, "--max-s", min=1.0, help="mission seconds the replay may run"),
    depth: int = typer.Option(1, "--depth", min=1, max=6,
                              help="levels of the block tree printed (2: each step's parts)"),
    as_json: bool = typer.Option(False, "--json", help="print the end as one JSON object"),
) -> None:
    """Replay a trial's world in-process (no link, no operator: the first help request ends it;
    a stow's setup runs first), printing each step of the mission as it ends and where the bag
    truly is."""
    from scenarios.replay import ReplayError, replay_trial

    say = (lambda text: typer.echo(text, err=True)) if as_json else typer.echo
    try:
        end = replay_trial(trial, out, max_s=max_s, depth=depth, say=say)
    except ReplayError as exc:
        typer.echo(f"scenarios replay: {exc}", err=True)
        raise typer.Exit(2) from exc
    figures = {"outcome": end.outcome, "stopped": end.stopped, "mission_s": round(end.mission_s, 1),
               "wall_s": round(end.wall_s, 1), "truth": end.truth}
    if as_json:
        typer.echo(json.dumps(figures, default=str))
    else:
        typer.echo(f"outcome {end.outcome or '-'}" + (f", stopped: {end.stopped}" if end.stopped else "")
                   + f"; {end.mission_s:.1f} mission s in {end.wall_s:.0f} s of wall time")


# `scenarios sweep FILE ...`: the latency sweep engine lives in scenarios/sweep.py.
from scenarios.sweep import cli as _sweep_cli  # noqa: E402

app.command(name="sweep")(_sweep_cli)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
