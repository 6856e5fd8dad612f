"""A ground station database fed with the messages of a mission that asked for help (the real
mission Block's tree, its state changes, a failure event, help requests made by the flight's own
code from a rendered world: :mod:`scenarios.bench._help_scene`), served by ``ground web``'s app
in this process for a real browser."""

from __future__ import annotations

import socket
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import uvicorn

from ground.console import Console
from ground.web.access import Sessions
from ground.web.app import make_app
from ground.web.geometry import load_surfaces
from scenarios.bench._help_scene import mission_tree
from shared.protocol import Event, Message, decode
from shared.states import ElementState as S
from shared.states import element_id
from shared.tree_mirror import encode_change, snapshot_message
from tests.ground.helpers import GroundDB

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "a-login-token-for-the-tests-0123456789"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def chromium() -> str:
    """Debian's chromium, installed with apt-get when missing (Playwright's download cannot be used here)."""
    if not Path(CHROMIUM).exists():
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=False, capture_output=True)
    if not Path(CHROMIUM).exists():
        subprocess.run(["sh", "-c", "apt-get update -qq && apt-get install -y -qq chromium"], check=False,
                       capture_output=True)
    if not Path(CHROMIUM).exists():
        pytest.fail("no /usr/bin/chromium and `apt-get install chromium` failed: install it (README, Tests)")
    return CHROMIUM
EPOCH = 10.0


class Mission:
    """The mission's downlink as the station records it, one message at a time."""

    def __init__(self, db: GroundDB) -> None:
        self.db = db
        self.seq = 0

    def snapshot(self, epoch: float = EPOCH) -> None:
        """The tree of the mission Block that started at ``epoch`` (sent when asked, or a new Block)."""
        elements, edges = mission_tree()
        self.db.down(snapshot_message(epoch, 2, 0, elements, edges, t=self.db.clock.now()))

    def state(self, path: str, state: S, t: float) -> None:
        self.db.down(decode(encode_change(element_id(path), state, t, EPOCH, self.seq)))
        self.seq += 1

    def down(self, message: Message) -> None:
        self.db.down(message)


def asking_for_help(db: GroundDB, help_request: Message) -> Mission:
    """The mission up to the press's help request: tree, steps done, the press failed, asking."""
    m = Mission(db)
    m.snapshot()
    m.state("remove_ctb", S.RUNNING, 10.0)
    for i, step in enumerate(("move_to_rack", "look", "approach")):
        m.state(f"remove_ctb.{step}", S.RUNNING, 11.0 + 10 * i)
        m.state(f"remove_ctb.{step}", S.SUCCEEDED, 20.0 + 10 * i)
    m.state("remove_ctb.press_buckle", S.RUNNING, 41.0)
    m.state("remove_ctb.press_buckle.recover", S.RUNNING, 60.0)
    m.state("remove_ctb.press_buckle.recover", S.FAILED, 85.0)
    m.down(Event("remove_ctb.press_buckle.recover", "failed", 85.0, {"reason": "not_released"}))
    m.state("remove_ctb.press_buckle", S.WAITING_OPERATOR, 89.0)
    m.down(help_request)
    return m


@dataclass
class Served:
    url: str
    console: Console
    sessions: Sessions
    server: uvicorn.Server
    thread: threading.Thread
    browsers: list = field(default_factory=list)  # Playwright contexts on it, closed first

    def stop(self) -> None:
        for context in self.browsers:
            context.close()
        self.server.should_exit = True
        self.thread.join(timeout=10)
        self.console.close()


def serve(run_dir: Path, console: Console, *, session_clock: Callable[[], float] = time.monotonic) -> Served:
    """``ground web``'s app over ``console`` on a free loopback port, in a thread; logins last
    an hour on ``session_clock``."""
    sessions = Sessions(TOKEN, 3600.0, clock=session_clock)
    app = make_app(console, sessions, load_surfaces(ROOT / "ops" / "map.yaml"))
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on",
                                                 timeout_graceful_shutdown=0.2))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    end = time.monotonic() + 10
    while not server.started and time.monotonic() < end:
        time.sleep(0.02)
    return Served(f"http://127.0.0.1:{port}", console, sessions, server, thread)


def lunar(db: GroundDB) -> None:
    """The station's record says the lunar profile; its delivery figures as the station writes them."""
    with db.store.transaction():
        db.store.put("station", {"clock": "wall", "profile": "lunar", "profile_name": "lunar", "run_id": "web"})
        db.store.put("delivery", {"t": db.clock.now(), "link_present": True, "pending": 1, "in_outage": False,
                                  "srtt": 2.61, "rtt_samples": 12, "loss_out": 0.01, "loss_in": 0.012,
                                  "payload_bytes": 3120, "overhead_bytes": 410, "ack_bytes": 900})


def login(browser, served: Served, path: str = "/", viewport: tuple[int, int] = (1500, 1000)):
    """A page of ``served`` at ``path`` in a new browser context, logged in with the token."""
    context = browser.new_context(viewport={"width": viewport[0], "height": viewport[1]})
    served.browsers.append(context)
    context.set_default_timeout(60_000)  # a loaded machine (the suite runs on 2 cores)
    page = context.new_page()
    page.goto(served.url + path)
    page.fill("#token", TOKEN)
    page.click("button[type=submit]")
    page.wait_for_url(served.url + path)
    return page
