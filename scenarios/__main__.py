"""`scenarios`: the main job (`run`), benchmarks (`bench NAME`) and latency sweeps (`sweep`)."""

from __future__ import annotations

import importlib
import json
import pkgutil

import typer

import scenarios.bench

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


# `scenarios sweep FILE ...`: the latency sweep engine lives in scenarios/sweep.py.
from scenarios.sweep import cli as _sweep_cli  # noqa: E402

app.command(name="sweep")(_sweep_cli)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
