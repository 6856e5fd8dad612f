"""The station in a browser (issue 15's figures), with a real ``ground web`` process over a
station database that this benchmark writes as the station does (``record_downlink``), and
Debian's headless Chromium driven by Playwright:

* ``state_change_shown_s``: from a StateReport's arrival at the ground (its ``received_at``) to the
  mission page drawing it (the page's own clock, the same machine's), over ``changes`` changes
  written at random moments; target <= 0.5 s.
* ``snapshot_overlay_s``: from a help request's arrival to its 640x480 snapshot drawn with the
  templates over it on the help page, the page opened at the arrival; target <= 1 s.
* ``foreign_requests``: requests the pages made anywhere but the station (no CDN); target 0.
"""

from __future__ import annotations

import dataclasses
import random
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from itertools import count
from pathlib import Path

from ground.records import create_tables
from ground.station import record_downlink
from ground.web.access import TOKEN_FILE, make_token
from scenarios.bench._help_scene import help_scene, mission_tree
from shared.auth import generate_key
from shared.delivery import Delivery
from shared.protocol import Message, encode
from shared.states import ElementState as S
from shared.states import element_id
from shared.store import Store
from shared.tree_mirror import encode_change, snapshot_message

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
CHANGES = 30
HELPS = 5
EPOCH = 10.0


class _Downlink:
    """Messages arriving at the ground now, recorded as the station records them."""

    def __init__(self, run_dir: Path) -> None:
        self.store = Store(run_dir / "ground.db")
        with self.store.transaction() as conn:
            create_tables(conn)
            self.store.put("station", {"clock": "wall", "profile": "lunar", "profile_name": "lunar", "run_id": "bench"})
        self._seq = count(1)

    def down(self, message: Message | bytes) -> tuple[int, float]:
        payload = message if isinstance(message, bytes) else encode(message)
        now = time.time()
        with self.store.transaction() as conn:
            record_downlink(conn, Delivery(0, 1, next(self._seq), now - 1.28, now, False, payload))
            row = conn.execute("SELECT MAX(id) FROM downlink").fetchone()[0]
        return row, now


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"ground web exited with {proc.returncode}: {proc.stderr.read().decode()[-500:]}")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError("ground web did not listen within 30 s")


def run(quiet: bool = False) -> dict:
    from playwright.sync_api import sync_playwright

    rng = random.Random(15)
    scene = help_scene()
    with tempfile.TemporaryDirectory(prefix="bench-web-") as tmp:
        run_dir, keys = Path(tmp) / "run", Path(tmp) / "keys"
        run_dir.mkdir()
        generate_key(keys, "bench")
        make_token(keys)
        link = _Downlink(run_dir)
        elements, edges = mission_tree()
        link.down(snapshot_message(EPOCH, 2, 0, elements, edges, t=EPOCH))
        port = _free_port()
        proc = subprocess.Popen([sys.executable, "-m", "ground", "web", "--run-dir", str(run_dir), "--keys", str(keys),
                                 "--port", str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        url = f"http://127.0.0.1:{port}"
        foreign: list[str] = []
        try:
            _wait_port(port, proc)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                context = browser.new_context(viewport={"width": 1500, "height": 1000})
                page = context.new_page()
                page.on("request", lambda r: foreign.append(r.url) if not r.url.startswith(url) else None)
                page.goto(url + "/")
                page.fill("#token", (keys / TOKEN_FILE).read_text().strip())
                page.click("button[type=submit]")
                page.locator('[data-path="remove_ctb"]').wait_for()
                shown = []
                leaves = [p for p, _, kind, _ in elements if kind == "task"]
                for i in range(CHANGES):
                    time.sleep(rng.uniform(0.05, 0.4))
                    path = leaves[i % len(leaves)]
                    row, arrived = link.down(encode_change(element_id(path), S.RUNNING, EPOCH + 1 + i, EPOCH, i))
                    page.wait_for_function("(row) => window.r2.renders.some((r) => r.row >= row)", arg=row)
                    drawn = page.evaluate("(row) => window.r2.renders.find((r) => r.row >= row).wall", row)
                    shown.append(drawn - arrived)
                overlay = []
                help_page = context.new_page()
                help_page.on("request", lambda r: foreign.append(r.url) if not r.url.startswith(url) else None)
                for i in range(HELPS):
                    _, arrived = link.down(dataclasses.replace(scene.adjust, id=f"h{i + 1}"))
                    help_page.goto(f"{url}/help/h{i + 1}")
                    help_page.wait_for_function("() => window.r2.drawn !== null")
                    overlay.append(help_page.evaluate("() => window.r2.drawn") - arrived)
                browser.close()
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    figures = {
        "state_change_shown_s": {"median": round(statistics.median(shown), 3),
                                 "p95": round(sorted(shown)[int(0.95 * (len(shown) - 1))], 3),
                                 "max": round(max(shown), 3), "n": len(shown), "target": 0.5},
        "snapshot_overlay_s": {"median": round(statistics.median(overlay), 3), "max": round(max(overlay), 3),
                               "n": len(overlay), "size": scene.adjust.view.size, "target": 1.0},
        "foreign_requests": len(foreign),
    }
    if not quiet:
        s, o = figures["state_change_shown_s"], figures["snapshot_overlay_s"]
        print(f"state change shown after reaching the ground: median {s['median']} s, p95 {s['p95']} s, "
              f"max {s['max']} s over {s['n']} (target <= 0.5 s)")
        print(f"640x480 snapshot with its overlay: median {o['median']} s, max {o['max']} s over {o['n']} "
              "(target <= 1 s)")
        print(f"requests beyond the station: {figures['foreign_requests']}")
    return figures
