"""``flight`` / ``python -m flight``: the flight process: dispatcher, delivery and, with ``--sim``,
the autonomy on the simulated robot (the scenario harness's faults and truth file beside it)."""

from __future__ import annotations

import json
import logging
import signal
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer
import zenoh

from flight.app import FlightApp
from flight.compute import MAX_COMPUTE_SCALE
from shared import keys as kx
from shared.auth import DEFAULT_KEYS_DIR, load_keys
from shared.bus import BusError, router_config, transport_of
from shared.clock import Clock, SharedClock, clock_from_spec
from shared.link import LinkEnd, open_link_end, store_path
from shared.link_profile import ProfileError, load_profile
from shared.seal import LinkSeal, SealSetupError
from shared.store import Store
from shared.tls import DEFAULT_TLS_DIR, TlsError, load_identity

if TYPE_CHECKING:
    from flight.autonomy import Autonomy
    from flight.simhost import SimHost

ROOT = Path(__file__).resolve().parents[1]
app = typer.Typer(add_completion=False, help=__doc__)
log = logging.getLogger("flight")


@app.command()
def run(
    listen: list[str] = typer.Option(None, "--listen", help="Zenoh listen endpoint(s) of the flight network."),
    connect: list[str] = typer.Option(None, "--connect", help="Zenoh endpoint(s) to connect to."),
    run_dir: Path = typer.Option(..., "--run-dir", help="Run folder: flight.db and flight.log go here."),
    clock: str = typer.Option("wall", "--clock", help="'wall' or a SharedClock file."),
    clock_master: bool = typer.Option(False, "--clock-master", help="Open the SharedClock as its master."),
    profile: str = typer.Option(None, "--profile", help="Link profile (seeds RTT and loss estimates)."),
    keys_dir: Path = typer.Option(DEFAULT_KEYS_DIR, "--keys", help="Folder of operator key files (and the link's state)."),
    link_key: str = typer.Option(None, "--link-key", help="Key id the link is sealed with (default: the first key)."),
    config: Path = typer.Option(ROOT / "ops" / "zenoh" / "flight.json5", "--config", help="Zenoh config."),
    tls_dir: Path = typer.Option(DEFAULT_TLS_DIR, "--tls", help="Folder of the CA's certificate and flight.pem/.key."),
    sim: bool = typer.Option(False, "--sim", help="Run the autonomy on the simulated robot (MuJoCo world)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated world's faults."),
    faults: Path = typer.Option(None, "--faults", help='JSON list of faults [{"name", "params"}] (harness only).'),
    world: Path = typer.Option(None, "--world", help="JSON of the drawn world (harness only; default: the nominal world)."),
    run_id: str = typer.Option("", "--run-id", help="Recording id shared by both sides' recordings."),
    compute_scale: float = typer.Option(1.0, "--compute-scale", min=0.0, max=MAX_COMPUTE_SCALE,
                                        help="Flight computer's slowness against this machine: its planning, IK "
                                             "and perception cost this many times their CPU time in mission time."),
) -> None:
    """Run the flight side until SIGTERM/SIGINT."""
    run_dir.mkdir(parents=True, exist_ok=True)
    _setup_logging(run_dir / "flight.log")
    try:
        link = load_profile(profile) if profile else None
        mission_clock = SharedClock(clock, master=True) if clock_master and clock != "wall" else clock_from_spec(clock)
        keys = load_keys(keys_dir)
        fault_list = _read_json(faults, "--faults") if faults else []
        world_data = _read_json(world, "--world") if world else None
        zenoh_config = router_config(config, network="flight", tls=load_identity(tls_dir, "flight"),
                                     listen=listen or (), connect=connect or ())
        seal = LinkSeal.load(keys_dir, "f", link_key)
    except (ProfileError, OSError, ValueError, TlsError, BusError, SealSetupError) as exc:
        typer.echo(f"flight: {exc}", err=True)
        raise typer.Exit(2) from exc
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    try:
        session = zenoh.open(zenoh_config)
    except zenoh.ZError as exc:  # e.g. the port is taken
        typer.echo(f"flight: cannot open the flight network's router: {exc}", err=True)
        raise typer.Exit(2) from exc
    try:
        end = open_link_end(
            session, name="f", peer="g", out_key=kx.DOWNLINK, in_key=kx.UPLINK,
            store=Store(store_path(run_dir, "flight")), seal=seal, clock=mission_clock, profile=link, outbound="down",
        )
    except SealSetupError as exc:  # a new store under an epoch another session used
        session.close()
        typer.echo(f"flight: {exc}", err=True)
        raise typer.Exit(2) from exc
    flight = FlightApp(end.endpoint, mission_clock, keys)
    transport = transport_of(zenoh_config)
    with flight.store.transaction():
        flight.store.put("transport", transport)
    host = autonomy = None
    if sim:
        try:
            host, autonomy = _simulation(flight, mission_clock, run_dir, run_id or run_dir.name, seed, fault_list,
                                         compute_scale, world_data, str(world))
        except ValueError as exc:  # a fault or world this simulation cannot make, a broken config file
            end.close()
            typer.echo(f"flight: {exc}", err=True)
            raise typer.Exit(2) from exc
    log.info("flight up: zenoh %s on %s (tls %s, access control %s), keys %s, link sealed with %s epoch %d, "
             "profile %s, clock %s%s, sim %s", transport["mode"], transport["listen"], transport["tls"],
             transport["access_control"], sorted(keys), seal.key_id, seal.epoch,
             link.name if link else None, clock, " (master)" if clock_master else "", sim)
    next_status = 0.0
    try:
        while not stop.is_set():
            flight.poll()
            busy = autonomy.tick() if autonomy is not None else False
            if host is not None:
                host.tick()
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + 0.5
                _write_status(flight, end)
            if not busy:
                end.endpoint.wait_inbox(0.05)
    finally:
        if autonomy is not None:
            autonomy.close()
        if host is not None:
            host.close()
        _write_status(flight, end)
        end.close()
        log.info("flight stopped; delivery %s", end.endpoint.stats())


def _simulation(flight: FlightApp, clock: Clock, run_dir: Path, run_id: str, seed: int,
                faults: list[dict], compute_scale: float, world: dict | None,
                world_source: str) -> tuple[SimHost, Autonomy]:
    """The simulated world (harness side) and the autonomy that sees it only through the robot.
    Imported here: a flight process without ``--sim`` never loads MuJoCo, pinocchio or OMPL."""
    from flight.autonomy import Autonomy
    from flight.robot.sim.world_spec import world_from_dict
    from flight.simhost import SimHost

    warp = None
    if isinstance(clock, SharedClock) and clock.master:
        # the idle (warp) rate is the clock's rate at the first start; a restart after a crash
        # may find the clock frozen by the dead master, so the first start's rate is kept
        warp = flight.store.get("clock.warp") or clock.rate
        with flight.store.transaction():
            flight.store.put("clock.warp", warp)
    host = SimHost(run_dir, clock, seed=seed, faults=faults, world=world_from_dict(world, world_source, ""))
    autonomy = Autonomy(flight, host.robot, clock, run_dir, run_id, planner_wrapper=host.planner,
                        on_mission_start=host.on_mission_start, warp=warp, compute_scale=compute_scale)
    return host, autonomy


def _read_json(path: Path, option: str) -> Any:
    """A harness file, or a ValueError naming the option and the file."""
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ValueError(f"{option} {path}: not valid JSON: {exc}") from None


def _write_status(flight: FlightApp, end: LinkEnd) -> None:
    """Figures for the scenario runner and the logs (flight.db, key ``flight``)."""
    with flight.store.transaction():
        flight.store.put("flight", {"t": flight.clock.now(), "link_present": end.peer_present(),
                                    "executed": flight.executed,
                                    "rejections_suppressed": flight.rejections_suppressed, **end.endpoint.stats()})


def _setup_logging(path: Path) -> None:
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    root = logging.getLogger()
    root.setLevel(logging.INFO)
    root.addHandler(handler)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
