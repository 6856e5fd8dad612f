"""A run's review in the browser: its summary, plots of what the link carried, and its rerun
recordings in rerun's web viewer, all served by the station itself behind its login.

The viewer's program (HTML-less: ``re_viewer.js`` and its WebAssembly) ships inside the rerun
CLI, which serves it over HTTP. :class:`ViewerAssets` starts that CLI on demand, bound to
loopback only, fetches the files once, keeps them and stops the process by its PID at once, so
no child of the station outlives it even when the station is killed; the browser never talks to
it (it fetches the program and the ``.rrd`` files from the station, with the station's session
cookie)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

from ground.console import Console
from ground.recording import review_files

__all__ = ["ViewerAssets", "ViewerError", "SUMMARY_FILE", "run_review", "recording_file"]

SUMMARY_FILE = "summary.json"
_ASSET_NAMES = frozenset({"re_viewer.js", "re_viewer_bg.wasm"})
_START_TIMEOUT_S = 20.0


class ViewerError(Exception):
    """The viewer's program cannot be served; the message says why."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rerun_exe() -> str | None:
    """The rerun CLI's own binary (rerun-sdk's ``rerun`` script is a Python wrapper that would
    outlive a stop as an orphan's parent), else the PATH's."""
    try:
        import rerun_cli
    except ImportError:
        return shutil.which("rerun")
    binary = Path(rerun_cli.__file__).parent / "rerun"
    return str(binary) if binary.is_file() else shutil.which("rerun")


class ViewerAssets:
    """The web viewer's files, from a rerun CLI started on first use (``--bind 127.0.0.1``:
    its web server and the gRPC proxy it also opens listen on loopback only)."""

    def __init__(self, exe: str | None = None) -> None:
        self.exe = exe or _rerun_exe()
        self.process: subprocess.Popen[bytes] | None = None
        self.base: str | None = None
        self._lock = threading.Lock()
        self._files: dict[str, tuple[bytes, str]] = {}

    def _start(self) -> str:
        if self.process is not None and self.process.poll() is None and self.base is not None:
            return self.base
        if self.exe is None:
            raise ViewerError("no rerun CLI here to serve the web viewer (pip install rerun-sdk)")
        web_port, grpc_port = _free_port(), _free_port()
        self.process = subprocess.Popen(
            [self.exe, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
             "--web-viewer-port", str(web_port), "--server-memory-limit", "0B"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        base = f"http://127.0.0.1:{web_port}"
        end = time.monotonic() + _START_TIMEOUT_S
        while time.monotonic() < end:
            if self.process.poll() is not None:
                raise ViewerError(f"the rerun web viewer server exited ({self.process.returncode}) at start")
            try:
                with urllib.request.urlopen(base + "/", timeout=1):
                    self.base = base
                    return base
            except OSError:
                time.sleep(0.1)
        self.stop()
        raise ViewerError(f"the rerun web viewer server did not answer within {_START_TIMEOUT_S:g} s")

    def file(self, name: str) -> tuple[bytes, str]:
        """One of the viewer's files and its media type (all fetched at the first ask, then kept)."""
        if name not in _ASSET_NAMES:
            raise ViewerError(f"no viewer file {name!r}")
        with self._lock:
            if name not in self._files:
                self._fetch_all()
            return self._files[name]

    def _fetch_all(self) -> None:
        """Every viewer file from a CLI started for it and stopped as soon as it has given them."""
        base = self._start()
        try:
            for asset in sorted(_ASSET_NAMES - self._files.keys()):
                try:
                    with urllib.request.urlopen(f"{base}/{asset}", timeout=60) as r:
                        self._files[asset] = (r.read(), r.headers.get_content_type())
                except (OSError, urllib.error.HTTPError) as exc:
                    raise ViewerError(f"the rerun web viewer server did not give {asset}: {exc}") from None
        finally:
            self.stop()

    def stop(self) -> None:
        """Stop the viewer's server if it runs (this process's child, by its PID)."""
        process, self.process, self.base = self.process, None, None
        if process is None or process.poll() is not None:
            return
        for sig in (signal.SIGTERM, signal.SIGKILL):  # its own process group (start_new_session), led by its PID
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, sig)
            try:
                process.wait(timeout=5)
                return
            except subprocess.TimeoutExpired:
                continue


def recording_file(run_dir: Path, name: str) -> Path:
    """One of the run's recordings by its file name (nothing else of the folder is served)."""
    for path in review_files(run_dir):
        if path.name == name:
            return path
    raise ViewerError(f"no recording {name!r} in this run")


def _summary(run_dir: Path) -> tuple[dict[str, Any] | None, str | None]:
    path = run_dir / SUMMARY_FILE
    if not path.is_file():
        return None, f"no {SUMMARY_FILE} in {run_dir} (the run has not finished, or it was not run by `scenarios`)"
    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"{path}: not readable as JSON ({exc})"
    if not isinstance(summary, dict):
        return None, f"{path}: not a JSON object"
    return summary, None


def run_review(console: Console) -> dict[str, Any]:
    """The station's run for its review page: the summary, the recordings, and the link's
    traffic from the station's own records (uplinked commands and downlinked messages, with
    when they were sent and when they arrived)."""
    run_dir = Path(console.run_dir)
    summary, problem = _summary(run_dir)
    conn = console.conn
    down = conn.execute("SELECT received_at, created, size, type FROM downlink ORDER BY received_at").fetchall()
    up = conn.execute("SELECT COALESCE(first_tx, queued_at, issued_at), length(payload), name, status FROM commands "
                      "ORDER BY 1").fetchall()
    return {
        "run_dir": str(run_dir),
        "summary": summary,
        "summary_problem": problem,
        "recordings": [{"name": p.name, "bytes": p.stat().st_size} for p in review_files(run_dir)],
        "down": [{"t": t, "age": t - c, "bytes": n, "type": k} for t, c, n, k in down],
        "up": [{"t": t, "bytes": n, "name": name, "status": s} for t, n, name, s in up],
    }
