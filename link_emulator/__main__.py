"""``link-emulator`` / ``python -m link_emulator``: run the bridge until SIGTERM or SIGINT."""

from __future__ import annotations

import logging
import signal
import sys
import threading
from pathlib import Path

import typer

from link_emulator.bridge import COUNTERS_FILE, LinkBridge
from shared.clock import clock_from_spec
from shared.link_profile import ProfileError, load_profile
from shared.tls import BRIDGE, DEFAULT_TLS_DIR, TlsError, load_identity

app = typer.Typer(add_completion=False, help=__doc__)


@app.command()
def run(
    profile: str = typer.Option(..., "--profile", help="Profile name (ops/links/NAME.yaml) or path."),
    ground_connect: list[str] = typer.Option(
        ..., "--ground-connect", help="Ground station's listen endpoint, e.g. tls/127.0.0.1:7447."
    ),
    flight_connect: list[str] = typer.Option(
        ..., "--flight-connect", help="Flight process's listen endpoint, e.g. tls/127.0.0.1:7448."
    ),
    tls_dir: Path = typer.Option(DEFAULT_TLS_DIR, "--tls", help=f"Folder of ca.pem and {BRIDGE}.pem/.key."),
    clock: str = typer.Option("wall", "--clock", help="'wall' or a SharedClock file."),
    seed: int = typer.Option(0, "--seed", help="Seed of every random decision of the link."),
    log_dir: Path = typer.Option(Path("."), "--log-dir", help=f"Where {COUNTERS_FILE} goes."),
) -> None:
    """Bridge the ground and flight Zenoh networks through a link profile."""
    try:
        link = load_profile(profile)
    except ProfileError as exc:
        typer.echo(f"link-emulator: bad profile: {exc}", err=True)
        raise typer.Exit(2) from exc
    try:
        mission_clock = clock_from_spec(clock)
    except (OSError, ValueError) as exc:
        typer.echo(f"link-emulator: cannot open clock {clock!r}: {exc}", err=True)
        raise typer.Exit(2) from exc
    over_tls = any(e.startswith("tls/") for e in [*ground_connect, *flight_connect])
    try:  # the bridge's certificate, presented to both routers
        tls = load_identity(tls_dir, BRIDGE) if over_tls else None
    except TlsError as exc:
        typer.echo(f"link-emulator: {exc}", err=True)
        raise typer.Exit(2) from exc
    log_dir.mkdir(parents=True, exist_ok=True)
    _setup_logging(log_dir)
    log = logging.getLogger("link_emulator")
    log.info("profile %s (%s), seed %d, clock %s", link.name, link.source, seed, clock)
    for name in ("up", "down"):
        d = link.direction(name)
        log.info(
            "%s: delay %.3f s, jitter %s/%g, loss %s (nominal %.3f), dup %.3f, reorder %.3f, "
            "bandwidth %s bit/s, queue %d B, outages %s from the %s",
            name, d.delay_s, d.jitter.distribution, d.jitter.scale, d.loss.model, d.nominal_loss,
            d.duplicate_p, d.reorder_p, d.bandwidth_bps or "unlimited", d.queue_bytes,
            [(o.start_s, o.duration_s) for o in d.outages], link.outages_from.replace("_", " "),
        )
    if link.contact_plan:
        log.info("contact plan (mission clock): gaps %s",
                 [(g.start_s, g.duration_s, g.every_s) for g in link.contact_plan.gaps])

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    bridge = LinkBridge(
        link, mission_clock, seed=seed, ground_connect=ground_connect,
        flight_connect=flight_connect, log_dir=log_dir, tls=tls,
    )
    bridge.start()
    log.info("bridging ground %s <-> flight %s%s", ground_connect, flight_connect,
             f" as {tls.common_name} ({tls.certificate})" if tls else "")
    while not stop.wait(0.5):
        pass
    final = bridge.stop()
    log.info(
        "stopped: up sent %d delivered %d dropped %d; down sent %d delivered %d dropped %d",
        final["up"]["sent"], final["up"]["delivered"], final["up"]["dropped"],
        final["down"]["sent"], final["down"]["delivered"], final["down"]["dropped"],
    )


def _setup_logging(log_dir: Path) -> None:
    fmt = logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s")
    root = logging.getLogger("link_emulator")
    root.setLevel(logging.INFO)
    for handler in (logging.StreamHandler(sys.stderr), logging.FileHandler(log_dir / "link-emulator.log")):
        handler.setFormatter(fmt)
        root.addHandler(handler)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
