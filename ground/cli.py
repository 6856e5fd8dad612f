"""``ground``: the operator's command line (station, send, watch, status, report, keys, procedure;
during a mission: help, adjust, place, resume, abort, pause, retry, skip, autonomy, tree, or all
of it in a browser: web; after it: review)."""

from __future__ import annotations

import logging
import os
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import typer
import zenoh
from rich.console import Console as RichConsole
from rich.progress import BarColumn, Progress, TextColumn
from rich.table import Table

from ground.console import Console, ConsoleError, CommandStatus, parse_args
from ground.inspection import inspection_table
from ground.procedures import ProcedureFileError, check_file, import_crew, latest_manifest, pack
from shared import values
from shared.auth import DEFAULT_KEYS_DIR, generate_key, rotate_key
from shared.bus import BusError, router_config, transport_of
from shared.clock import clock_from_spec
from shared.errors import FieldError
from shared.link_profile import ProfileError, load_profile
from shared.operator_vocabulary import AUTONOMY_LEVELS, MAX_OFFSET_M, MAX_ROTATION_DEG, Action
from shared.procedure import Manifest, ManifestError
from shared.tls import DEFAULT_TLS_DIR, PROCESSES, TlsError, load_identity, make_pki

ROOT = Path(__file__).resolve().parents[1]
app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
keys_app = typer.Typer(add_completion=False, no_args_is_help=True, help="Operator keys.")
app.add_typer(keys_app, name="keys")
procedure_app = typer.Typer(add_completion=False, no_args_is_help=True,
                            help="Procedures: Blocks as files, checked against the flight's library, uplinked, run by name.")
app.add_typer(procedure_app, name="procedure")
out = RichConsole()
err = RichConsole(stderr=True)

RunDir = typer.Option(Path(os.environ.get("R2_RUN_DIR", "runs/latest")), "--run-dir",
                      help="Run folder of the station (env R2_RUN_DIR).")
KeysDir = typer.Option(DEFAULT_KEYS_DIR, "--keys", help="Folder of operator key files.")


def _console(run_dir: Path, keys_dir: Path = DEFAULT_KEYS_DIR, key_id: str | None = None, sender: str = "op") -> Console:
    try:
        return Console(run_dir, keys_dir=keys_dir, key_id=key_id, sender=sender)
    except (ConsoleError, ProfileError, OSError) as exc:
        err.print(f"[red]ground:[/] {exc}")
        raise typer.Exit(2) from exc


@app.command()
def station(
    listen: list[str] = typer.Option(None, "--listen", help="Zenoh listen endpoint(s) of the ground network."),
    connect: list[str] = typer.Option(None, "--connect", help="Zenoh endpoint(s) to connect to."),
    run_dir: Path = typer.Option(..., "--run-dir", help="Run folder: ground.db and ground.log go here."),
    clock: str = typer.Option("wall", "--clock", help="'wall' or a SharedClock file."),
    profile: str = typer.Option(None, "--profile", help="Link profile (expected arrival times, seeds)."),
    config: Path = typer.Option(ROOT / "ops" / "zenoh" / "ground.json5", "--config", help="Zenoh config."),
    tls_dir: Path = typer.Option(DEFAULT_TLS_DIR, "--tls", help="Folder of the CA's certificate and ground.pem/.key."),
    run_id: str = typer.Option(None, "--run-id", help="Recording id of ground.rrd (default: the run folder's name)."),
    record: bool = typer.Option(True, "--record/--no-record", help="Write the rerun recording ground.rrd."),
    keys_dir: Path = KeysDir,
    link_key: str = typer.Option(None, "--link-key", help="Key id the link is sealed with (default: the first key)."),
) -> None:
    """Run the ground station until SIGTERM/SIGINT."""
    from ground.station import Station
    from shared.seal import LinkSeal, SealSetupError

    run_dir.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(run_dir / "ground.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    logging.getLogger().addHandler(handler)
    logging.getLogger().setLevel(logging.INFO)
    try:
        link = load_profile(profile) if profile else None
        mission_clock = clock_from_spec(clock)
        zenoh_config = router_config(config, network="ground", tls=load_identity(tls_dir, "ground"),
                                     listen=listen or (), connect=connect or ())
        seal = LinkSeal.load(keys_dir, "g", link_key)
    except (ProfileError, OSError, ValueError, TlsError, BusError, SealSetupError) as exc:
        err.print(f"[red]ground station:[/] {exc}")
        raise typer.Exit(2) from exc
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    try:
        session = zenoh.open(zenoh_config)
    except zenoh.ZError as exc:  # e.g. the port is taken
        err.print(f"[red]ground station:[/] cannot open the ground network's router: {exc}")
        raise typer.Exit(2) from exc
    transport = transport_of(zenoh_config)
    try:
        st = Station(session, run_dir, mission_clock, seal, clock_spec=clock, profile=link, run_id=run_id,
                     record=record, transport=transport)
    except SealSetupError as exc:  # a new store under an epoch another session used
        session.close()
        err.print(f"[red]ground station:[/] {exc}")
        raise typer.Exit(2) from exc
    logging.getLogger("ground.station").info(
        "station up: zenoh %s on %s (tls %s, access control %s), profile %s, link sealed with %s epoch %d",
        transport["mode"], transport["listen"], transport["tls"], transport["access_control"], link and link.name,
        seal.key_id, seal.epoch)
    st.run(stop)


@app.command()
def send(
    command: str = typer.Argument(..., help="command name, e.g. ping"),
    args: list[str] = typer.Argument(None, help="arguments as key=value (values read as JSON if they parse)"),
    run_dir: Path = RunDir,
    keys_dir: Path = KeysDir,
    key_id: str = typer.Option(None, "--key", help="key id (default: the first key in --keys)"),
    sender: str = typer.Option("op", "--sender", help="operator name (its own sequence numbers)"),
    lifetime: float = typer.Option(None, "--lifetime", help="seconds the command stays valid"),
    no_wait: bool = typer.Option(False, "--no-wait", help="print the id and return at once"),
    timeout: float = typer.Option(600.0, "--timeout", help="wall seconds to wait for the answer"),
) -> None:
    """Sign a command, queue it on the link, and follow it to its acknowledgement."""
    console = _console(run_dir, keys_dir, key_id, sender)
    try:
        cid = console.send(command, parse_args(args or []), lifetime=lifetime)
    except ConsoleError as exc:
        err.print(f"[red]ground send:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"command [bold]{cid}[/] {command} queued")
    if not no_wait:
        _answer(console, cid, timeout)


def _follow(console: Console, cid: str, timeout: float) -> CommandStatus:
    """A progress bar over the expected round trip of the link profile."""
    profile = console.profile
    up = profile.up.nominal_delay_s if profile else 0.0
    rtt = profile.rtt_s if profile else 0.0
    issued = console.command(cid).issued_at
    if profile:
        out.print(f"link {profile.name}: expected at flight in {up:.2f} s, acknowledgement in {rtt:.2f} s")
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.fields[info]}"),
                  console=out, transient=True) as progress:
        task = progress.add_task(cid, total=max(rtt, 1e-9), info="")

        def tick(status: CommandStatus) -> None:
            elapsed = console.clock.now() - issued
            where = "at flight (expected)" if elapsed >= up else "going up"
            progress.update(task, completed=min(elapsed, rtt), info=f"{status.status}, {where}, t+{elapsed:.2f} s")

        return console.wait(cid, wall_timeout=timeout, poll_wall_s=0.05, on_tick=tick)


@app.command()
def watch(
    run_dir: Path = RunDir,
    follow: bool = typer.Option(True, "--follow/--once", help="keep watching, or print what is there and exit"),
    after: int = typer.Option(0, "--after", help="only rows after this id"),
) -> None:
    """Print downlinked messages as they arrive, with their age (now - creation time)."""
    console = _console(run_dir)
    last = after
    try:
        while True:
            for row in console.downlink(after=last):
                last = row["id"]
                age = console.clock.now() - row["created"]
                body = {k: v for k, v in row["body"].items() if k != "type"}
                out.print(f"[dim]{row['id']:>5}[/] age {age:8.2f} s  [bold]{row['type']}[/] {body}")
            if not follow:
                return
            time.sleep(0.2)
    except KeyboardInterrupt:
        return


@app.command()
def status(run_dir: Path = RunDir) -> None:
    """Link state and counters, pending commands, the last report."""
    s = _console(run_dir).status()
    link = s["link"]
    table = Table(title=f"link {s['station'].get('profile_name') or '?'} at t={s['now']:.2f}")
    for col in ("direction", "sent", "delivered", "dropped", "duplicated", "bytes sent", "queued", "outage"):
        table.add_column(col)
    if link:
        for d in ("up", "down"):
            c = link[d]
            table.add_row(d, str(c["sent"]), str(c["delivered"]), str(c["dropped"]), str(c["duplicated"]),
                          str(c["bytes_sent"]), str(c["queued"]), "LOS" if c.get("in_outage") else "")
        age = s["now"] - link.get("received_at", s["now"])
        table.caption = f"counters {age:.1f} s old"
    else:
        table.caption = "no counters from the link emulator yet (is it running?)"
    out.print(table)
    d = s["delivery"] or {}
    if d:
        out.print(f"delivery: srtt {d['srtt']:.2f} s, loss up {d['loss_out']:.1%}, loss down {d['loss_in']:.1%}, "
                  f"{d['copies_out']} copies, {d['pending']} bundles unacknowledged, "
                  f"{d['retransmissions']} retransmissions"
                  + (", nothing heard from the flight: an outage, probing" if d.get("in_outage") else ""))
        refused = {k.removeprefix("refused_"): v for k, v in d.items() if k.startswith("refused_") and v}
        out.print(f"link sealed with key {d.get('link_key')} epoch {d.get('link_epoch')}; refused from the link: "
                  + (", ".join(f"{k} {v}" for k, v in sorted(refused.items())) or "nothing"))
    out.print(f"commands: {s['commands'] or 'none'}")
    for p in s["pending"]:
        out.print(f"  pending {p['id']} {p['name']}: {p['status']}, age {s['now'] - p['issued_at']:.2f} s")
    last = s["last_report"]
    if last:
        out.print(f"last report: #{last['id']} {last['type']} {last['body']}, age {s['now'] - last['created']:.2f} s")


@app.command()
def report(run_dir: Path = RunDir) -> None:
    """The last final report: its outcome and figures, and an inspection's table (inspect-rack)."""
    console = _console(run_dir)
    final = console.final_report()
    if final is None:
        err.print("no final report has come down yet")
        raise typer.Exit(1)
    body = final["body"]
    figures = dict(body.get("figures") or {})
    out.print(f"final report #{final['id']}: [bold]{body.get('outcome')}[/] at t={body.get('t', 0.0):.2f}, "
              f"age {console.clock.now() - final['created']:.2f} s")
    table = inspection_table(figures)
    figures.pop("inspection", None)
    out.print(f"figures: {figures}")
    if table is not None:
        out.print(table)


# ---------------------------------------------------------------- the mission's operator actions
NoWait = typer.Option(False, "--no-wait", help="print the id and return at once")
Timeout = typer.Option(600.0, "--timeout", help="wall seconds to wait for the acknowledgement")
Request = typer.Option("", "--request", help="the help request this answers (see `ground help`)")
Target = typer.Argument("", help="element path (default: the mission Block)")


def _act(run_dir: Path, what: str, do: Callable[[Console], str], no_wait: bool, timeout: float,
         keys_dir: Path = DEFAULT_KEYS_DIR) -> None:
    """Sign and send one operator action, then follow it to its acknowledgement."""
    console = _console(run_dir, keys_dir)
    try:
        cid = do(console)
    except ConsoleError as exc:
        err.print(f"[red]ground {what}:[/] {exc} (nothing was sent)")
        raise typer.Exit(2) from exc
    out.print(f"action [bold]{cid}[/] {what} queued")
    if not no_wait:
        _answer(console, cid, timeout)


def _answer(console: Console, cid: str, timeout: float) -> None:
    """Follow a queued command or action to flight's answer; the exit code says which."""
    final = _follow(console, cid, timeout)
    if final.status == "accepted":
        out.print(f"[green]accepted[/] by flight, ack after {final.answered_at - final.issued_at:.2f} s")
    elif final.status in ("rejected", "expired"):
        out.print(f"[red]{final.status}[/]: {final.code} {final.detail or ''}")
        raise typer.Exit(1)
    else:
        out.print(f"[yellow]still {final.status}[/] after {timeout:g} s of waiting (ground status shows it)")
        raise typer.Exit(3)


@app.command("help")
def help_(
    run_dir: Path = RunDir,
    show_all: bool = typer.Option(False, "--all", help="answered ones too"),
) -> None:
    """Pending help requests, each with its snapshot saved as a JPEG file.

    For each: id, reason, step, the estimates the robot used, what it tried, the image path."""
    console = _console(run_dir)
    requests = console.help_requests(pending_only=not show_all)
    if not requests:
        out.print("no pending help requests" if not show_all else "no help requests came down")
        return
    now = console.clock.now()
    table = Table(title=f"help requests at t={now:.1f}")
    for col in ("id", "step", "reason", "estimates used", "tried", "asked", "state", "snapshot"):
        table.add_column(col, overflow="fold")
    for h in requests:
        est = "\n".join(f"{obj}: {_fmt_pose(p)}" for obj, p in h.estimates.items()) or "-"
        tried = "\n".join(_fmt_tried(t) for t in h.tried) or "-"
        state = "pending" if h.pending else ", ".join(f"{a['name']} {a['id']} {a['status']}" for a in h.answers) or "closed"
        table.add_row(h.id, h.element, h.reason, est, tried, f"t={h.t:.1f}, {now - h.t:.1f} s ago", state,
                      str(h.jpeg_path) if h.jpeg_path else "no image")
    out.print(table)
    for h in requests:
        if h.jpeg_path:
            out.print(f"snapshot of {h.id}: {h.jpeg_path}", soft_wrap=True)
        if h.pending:
            examples = [text for action, text in (
                (Action.PLACE, f"`ground place OBJECT --at X,Y,Z --rpy R,P,Y --request {h.id}`"),
                (Action.ADJUST, f"`ground adjust OBJECT --dz 0.01 --request {h.id}`"),
                (Action.RESET, f"`ground reset --request {h.id}`"),
                (Action.SKIP, f"`ground skip --request {h.id}`"),
                (Action.RETRY, f"`ground retry --request {h.id}`")) if action in h.responses]
            out.print(f"answer {h.id} with one of {', '.join(h.responses)}"
                      + (f", e.g. {' or '.join(examples[:2])}" if examples else ""))


def _fmt_tried(item) -> str:  # noqa: ANN001 - one entry of the context's "tried" list
    if isinstance(item, dict):
        keys = [k for k in ("event", "reason", "result", "lateral_m", "vertical_m", "detail") if k in item]
        return " ".join(f"{item[k]}" if k in ("event", "reason", "result") else f"{k}={item[k]}" for k in keys) or str(item)
    return str(item)


def _fmt_pose(pose) -> str:  # noqa: ANN001 - {"position": [...], "quaternion": [...]} from the downlink
    if not isinstance(pose, dict):
        return str(pose)
    pos = pose.get("position")
    q = pose.get("quaternion")
    text = "p=(" + ", ".join(f"{v:.3f}" for v in pos) + ")" if isinstance(pos, list) else ""
    if isinstance(q, list):
        text += " q=(" + ", ".join(f"{v:.3f}" for v in q) + ")"
    return text or str(pose)


@app.command(help=f"Set an object's template offset (at most {MAX_OFFSET_M:g} m and {MAX_ROTATION_DEG:g} deg on each axis)."
                  "\n\nWith --request it answers that help request and the robot resumes from the failed step.")
def adjust(
    obj: str = typer.Argument(..., metavar="OBJECT", help="object whose template to move, e.g. restraint"),
    dx: float = typer.Option(0.0, "--dx", help="metres, odom x"),
    dy: float = typer.Option(0.0, "--dy", help="metres, odom y"),
    dz: float = typer.Option(0.0, "--dz", help="metres, odom z"),
    droll: float = typer.Option(0.0, "--droll", help="degrees about odom x"),
    dpitch: float = typer.Option(0.0, "--dpitch", help="degrees about odom y"),
    dyaw: float = typer.Option(0.0, "--dyaw", help="degrees about odom z"),
    request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait, timeout: float = Timeout,
    keys_dir: Path = KeysDir,
) -> None:
    _act(run_dir, "adjust", lambda c: c.adjust(obj, request=request, dx=dx, dy=dy, dz=dz, droll=droll,
                                                dpitch=dpitch, dyaw=dyaw), no_wait, timeout, keys_dir)


def _triple(text: str, option: str) -> list[float]:
    try:
        return values.numbers([values.from_text(v) for v in text.split(",")], option, 3)
    except FieldError as exc:
        raise typer.BadParameter(f"{exc} (three numbers separated by commas, e.g. 0,0,180)") from None


@app.command()
def place(
    obj: str = typer.Argument(..., metavar="OBJECT", help="object with no template, e.g. restraint"),
    at: str = typer.Option(..., "--at", metavar="X,Y,Z", help="metres, odom, e.g. 2.03,-0.20,1.16"),
    rpy: str = typer.Option("0,0,0", "--rpy", help="roll,pitch,yaw in degrees (odom axes, extrinsic x-y-z)"),
    request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait, timeout: float = Timeout,
    keys_dir: Path = KeysDir,
) -> None:
    """Put in the template of an object perception has not found (its marker hidden), where the
    snapshot shows it. Refused while perception has a template of it (use adjust).

    With --request it answers that help request and the robot looks again, then goes on."""
    position, angles = _triple(at, "--at"), _triple(rpy, "--rpy")
    _act(run_dir, "place", lambda c: c.place(obj, position, angles, request=request), no_wait, timeout, keys_dir)


@app.command()
def resume(target: str = Target, request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait,
           timeout: float = Timeout, keys_dir: Path = KeysDir) -> None:
    """Resume a paused element (or answer a help request with resume)."""
    _act(run_dir, "resume", lambda c: c.resume(target, request=request), no_wait, timeout, keys_dir)


@app.command()
def abort(target: str = Target, request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait,
          timeout: float = Timeout, keys_dir: Path = KeysDir) -> None:
    """Abort the mission (or an element): the robot stops safely."""
    _act(run_dir, "abort", lambda c: c.abort(target, request=request), no_wait, timeout, keys_dir)


@app.command()
def reset(request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait, timeout: float = Timeout,
          keys_dir: Path = KeysDir) -> None:
    """After an e-stop: clear the robot's faults and let the paused mission go on (refused while
    the fault's cause persists; interrupted motions are planned again from where the arm stopped)."""
    _act(run_dir, "reset", lambda c: c.reset(request=request), no_wait, timeout, keys_dir)


@app.command()
def pause(target: str = Target, run_dir: Path = RunDir, no_wait: bool = NoWait, timeout: float = Timeout,
          keys_dir: Path = KeysDir) -> None:
    """Pause the mission (or an element)."""
    _act(run_dir, "pause", lambda c: c.pause(target), no_wait, timeout, keys_dir)


@app.command()
def retry(target: str = Target, request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait,
          timeout: float = Timeout, keys_dir: Path = KeysDir) -> None:
    """Retry the failed step (answering a help request with --request)."""
    _act(run_dir, "retry", lambda c: c.retry(target, request=request), no_wait, timeout, keys_dir)


@app.command()
def skip(target: str = Target, request: str = Request, run_dir: Path = RunDir, no_wait: bool = NoWait,
         timeout: float = Timeout, keys_dir: Path = KeysDir) -> None:
    """Skip the step, going on as if it had succeeded."""
    _act(run_dir, "skip", lambda c: c.skip(target, request=request), no_wait, timeout, keys_dir)


@app.command()
def autonomy(level: str = typer.Argument(..., help=" | ".join(AUTONOMY_LEVELS)), run_dir: Path = RunDir,
             no_wait: bool = NoWait, timeout: float = Timeout, keys_dir: Path = KeysDir) -> None:
    """Set the robot's autonomy level (which transitions it may take without asking)."""
    _act(run_dir, "autonomy", lambda c: c.autonomy(level), no_wait, timeout, keys_dir)


@app.command()
def tree(
    run_dir: Path = RunDir,
    ask: bool = typer.Option(True, "--ask/--no-ask", help="send `tree` when the ground has no (complete) snapshot"),
    wait: float = typer.Option(0.0, "--wait", help="wall seconds to wait for the snapshot asked for"),
) -> None:
    """The mission's block tree with live states (mirrored from the TreeSnapshot and StateReports)."""
    console = _console(run_dir)
    mirror = console.tree()
    if mirror.needs_snapshot and ask:
        try:
            cid = console.request_tree()
        except ConsoleError as exc:
            err.print(f"[red]ground tree:[/] {exc}")
            raise typer.Exit(2) from exc
        out.print(f"asked flight for the tree ({cid}); it arrives one round trip from now")
        end = time.monotonic() + wait
        while mirror.needs_snapshot and time.monotonic() < end:
            time.sleep(0.1)
            mirror = console.tree()
    if mirror.epoch is None:
        out.print("no tree has come down yet")
        return
    out.print(mirror.rich_tree())
    pending = console.help_requests()
    for h in pending:
        out.print(f"[bold magenta]HELP {h.id}[/] at {h.element}: {h.reason}")


@app.command()
def web(
    run_dir: Path = RunDir,
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on (beyond loopback only with TLS)."),
    port: int = typer.Option(8080, "--port", help="Port to listen on."),
    keys_dir: Path = KeysDir,
    key_id: str = typer.Option(None, "--key", help="key id actions are signed with (default: the first key)"),
    sender: str = typer.Option("web", "--sender", help="operator name of the page's actions (own sequence numbers)"),
    tls_cert: Path = typer.Option(None, "--tls-cert", help="PEM certificate (required beyond loopback)."),
    tls_key: Path = typer.Option(None, "--tls-key", help="PEM private key of --tls-cert."),
    session_hours: float = typer.Option(8.0, "--session-hours", help="How long a login lasts."),
    rack_map: Path = typer.Option(ROOT / "ops" / "map.yaml", "--map", help="The rack map (surfaces a click lands on)."),
) -> None:
    """Serve the station in a browser: the mission live, help requests with their pictures,
    corrections by nudging and by clicking (signed like the CLI's). Log in with the token of
    `ground keys web-token`."""
    import uvicorn

    from ground.web.access import AccessError, Sessions, check_bind, read_token
    from ground.web.app import make_app
    from ground.web.geometry import load_surfaces

    try:
        check_bind(host, tls_cert, tls_key)
        token = read_token(keys_dir)
        surfaces = load_surfaces(rack_map)
        values.number(session_hours, "--session-hours", low=0.0, open_low=True, unit="h")
    except (AccessError, FieldError) as exc:
        err.print(f"[red]ground web:[/] {exc}")
        raise typer.Exit(2) from exc
    console = _console(run_dir, keys_dir, key_id, sender)
    try:
        console.key()
    except ConsoleError as exc:
        err.print(f"[red]ground web:[/] {exc}")
        raise typer.Exit(2) from exc
    app_ = make_app(console, Sessions(token, session_hours * 3600), surfaces, secure_cookie=tls_cert is not None)
    scheme = "https" if tls_cert else "http"
    out.print(f"the station of {run_dir} at {scheme}://{host}:{port}/ (log in with {keys_dir / 'web.token'})")
    uvicorn.run(app_, host=host, port=port, log_level="warning", ssl_certfile=tls_cert and str(tls_cert),
                ssl_keyfile=tls_key and str(tls_key))


@app.command()
def review(
    run: str = typer.Argument(..., help="run folder, or a run id under runs/"),
    viewer: bool = typer.Option(True, "--viewer/--print", help="open the viewer if a display is available"),
) -> None:
    """Open the run's flight.rrd and ground.rrd together in the rerun viewer (or print the command)."""
    from ground.recording import review_files

    run_dir = Path(run)
    if not run_dir.is_dir():
        run_dir = ROOT / "runs" / run
    if not run_dir.is_dir():
        err.print(f"[red]ground review:[/] no run folder {run!r} (nor runs/{run})")
        raise typer.Exit(2)
    files = review_files(run_dir)
    if not files:
        err.print(f"[red]ground review:[/] no .rrd recordings in {run_dir}")
        raise typer.Exit(2)
    argv = ["rerun", *map(str, files)]
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    exe = shutil.which("rerun") or (str(ROOT / ".venv" / "bin" / "rerun") if (ROOT / ".venv/bin/rerun").exists() else None)
    if viewer and display and exe:
        out.print(f"opening {' '.join(argv[1:])} in the rerun viewer")
        subprocess.Popen([exe, *argv[1:]], start_new_session=True)
        return
    out.print("no display for the viewer here; to review the run, run:" if viewer else "to review the run, run:")
    out.print(" ".join(argv), soft_wrap=True)


@keys_app.command("generate")
def keys_generate(
    keys_dir: Path = KeysDir,
    key_id: str = typer.Option(None, "--key-id", help="name of the key (default: random)"),
) -> None:
    """Create an operator key file (copy it to the flight side's --keys folder)."""
    try:
        key, path = generate_key(keys_dir, key_id)
    except (FileExistsError, OSError) as exc:
        err.print(f"[red]ground keys:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"key [bold]{key.key_id}[/] written to {path} (keep it secret), link epoch {key.epoch}")


@keys_app.command("web-token")
def keys_web_token(
    keys_dir: Path = KeysDir,
    force: bool = typer.Option(False, "--force", help="Replace the existing token (logs every browser out)."),
) -> None:
    """Make the login token of `ground web` (web.token beside the operator keys, 0600)."""
    from ground.web.access import AccessError, make_token

    try:
        path = make_token(keys_dir, replace=force)
    except (AccessError, OSError) as exc:
        err.print(f"[red]ground keys web-token:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"login token written to {path} (keep it secret; paste it into the station's login page)")


@keys_app.command("tls")
def keys_tls(
    tls_dir: Path = typer.Option(DEFAULT_TLS_DIR, "--dir", help="Folder to write the CA and the certificates to."),
    flight_host: list[str] = typer.Option(None, "--flight-host", help="Name or address the flight router is at."),
    ground_host: list[str] = typer.Option(None, "--ground-host", help="Name or address the ground router is at."),
    force: bool = typer.Option(False, "--force", help="Replace an existing folder (a new CA: copy every file again)."),
) -> None:
    """Make the mission's CA and a certificate for each of flight, ground station and link
    emulator (TLS with client certificates on both Zenoh networks)."""
    hosts = {"flight": flight_host or [], "ground": ground_host or []}
    try:
        make_pki(tls_dir, hosts, replace=force)
    except (FileExistsError, OSError, ValueError) as exc:
        err.print(f"[red]ground keys tls:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"CA and certificates written to {tls_dir}: " + ", ".join(f"{p}.pem/.key" for p in PROCESSES)
              + "; ca.key stays here. Copy ca.pem and each process's pair to its host (see README, Deployment).")


@keys_app.command("rotate")
def keys_rotate(
    key_id: str = typer.Option(..., "--key-id", help="the key whose next link epoch to set up"),
    keys_dir: Path = KeysDir,
) -> None:
    """Set up the key's next link epoch (with the ground and flight stopped): new link keys, and
    everything sealed under earlier epochs refused. Copy the key file to the flight's folder."""
    from shared.seal import SealSetupError

    try:
        key = rotate_key(keys_dir, key_id)
    except (SealSetupError, OSError, ValueError) as exc:
        err.print(f"[red]ground keys rotate:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"key [bold]{key.key_id}[/] is at link epoch {key.epoch}; both sides' link states in {keys_dir} "
              "start it fresh")


# ------------------------------------------------------------------------------ procedures
ManifestFile = typer.Option(None, "--manifest", help="a manifest saved by `ground procedure manifest --out` "
                            "(default: the last one the flight sent to this station)")


def _manifest(run_dir: Path, manifest_file: Path | None) -> Manifest:
    try:
        if manifest_file is not None:
            return Manifest.decode(manifest_file.read_bytes())
        console = _console(run_dir)
        try:
            found = latest_manifest(console)
        finally:
            console.close()
    except (OSError, ManifestError, ConsoleError) as exc:
        err.print(f"[red]ground procedure:[/] no usable manifest: {exc}")
        raise typer.Exit(2) from exc
    if found is None:
        err.print("[red]ground procedure:[/] the flight has sent no library manifest yet: run `ground procedure manifest`")
        raise typer.Exit(2)
    return found


@procedure_app.command("manifest")
def procedure_manifest(
    run_dir: Path = RunDir, keys_dir: Path = KeysDir,
    save: Path = typer.Option(None, "--out", help="also write the manifest to this file"),
    timeout: float = typer.Option(600.0, "--timeout", help="wall seconds to wait for it"),
) -> None:
    """Ask the flight for its library (Tasks and Blocks, their params and events) and list it."""
    console = _console(run_dir, keys_dir)
    cid = console.send("library", {})
    _answer(console, cid, timeout)
    row = console.wait_event(cid, "library", wall_timeout=timeout)
    manifest = latest_manifest(console) if row is not None else None
    if manifest is None:
        err.print("[red]ground procedure manifest:[/] the flight accepted the request but no manifest came down")
        raise typer.Exit(3)
    if save is not None:
        save.write_bytes(manifest.encode())
    table = Table("element", "kind", "parameters (type, range)", "emits")
    for name, e in sorted(manifest.elements.items()):
        params = ", ".join(f"{p.name}: {p.type.__name__ if p.type is not object else 'any'}"
                           + (f" {list(p.range)}" if p.range else "") for p in e.params.values())
        table.add_row(name, e.kind, params, ", ".join(e.emits))
    out.print(table)


@procedure_app.command("check")
def procedure_check(
    file: Path = typer.Argument(..., help="the procedure (a Block YAML file)"),
    run_dir: Path = RunDir, manifest_file: Path = ManifestFile,
) -> None:
    """Check a procedure against the flight's library: every error with its line and field."""
    _, problems = check_file(file, _manifest(run_dir, manifest_file))
    for p in problems:
        typer.echo(p)
    if problems:
        raise typer.Exit(1)
    out.print(f"[green]{file}: no problems[/]")


@procedure_app.command("send")
def procedure_send(
    file: Path = typer.Argument(..., help="the procedure (a Block YAML file)"),
    name: str = typer.Option(None, "--name", help="its name on board (default: the file name)"),
    run_dir: Path = RunDir, keys_dir: Path = KeysDir, manifest_file: Path = ManifestFile,
    no_wait: bool = typer.Option(False, "--no-wait", help="print the id and return at once"),
    timeout: float = typer.Option(600.0, "--timeout", help="wall seconds to wait for the answer"),
) -> None:
    """Check a procedure, then uplink it signed; on board it is checked again and kept, and
    `ground send NAME [key=value ...]` runs it."""
    name = name or file.stem
    text, problems = check_file(file, _manifest(run_dir, manifest_file), name)
    for p in problems:
        typer.echo(p)
    if problems:
        err.print(f"[red]ground procedure send:[/] {len(problems)} problems: nothing was sent")
        raise typer.Exit(1)
    try:
        data = pack(text)
    except ValueError as exc:
        err.print(f"[red]ground procedure send:[/] {exc}")
        raise typer.Exit(2) from exc
    console = _console(run_dir, keys_dir)
    try:
        cid = console.send("procedure", {"name": name, "data": data})
    except ConsoleError as exc:
        err.print(f"[red]ground procedure send:[/] {exc}")
        raise typer.Exit(2) from exc
    out.print(f"command [bold]{cid}[/] procedure {name} ({len(data)} bytes) queued")
    if not no_wait:
        _answer(console, cid, timeout)


@procedure_app.command("import")
def procedure_import(
    file: Path = typer.Argument(..., help="a crew procedure (YAML: title, numbered steps of action, object, check)"),
    save: Path = typer.Option(None, "--out", help="write the Block here (default: print it)"),
    run_dir: Path = RunDir, manifest_file: Path = ManifestFile,
) -> None:
    """Translate a crew procedure into a Block of the flight's library; name what cannot be."""
    try:
        result = import_crew(file, _manifest(run_dir, manifest_file))
    except ProcedureFileError as exc:
        err.print(f"[red]ground procedure import:[/] {exc}")
        raise typer.Exit(2) from exc
    for problem in result.unmapped:
        typer.echo(f"not imported: {problem}", err=True)
    if save is not None:
        save.write_text(result.text)
        out.print(f"wrote {save}")
    else:
        typer.echo(result.text)
