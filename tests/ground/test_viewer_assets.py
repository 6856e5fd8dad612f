"""The web viewer's program comes from a rerun CLI the station starts for the fetch and stops at
once, so no child of the station outlives it (a station killed with SIGKILL cannot stop it)."""

from __future__ import annotations

import os

import pytest

from ground.web.review import ViewerAssets, ViewerError


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as stat:  # a reaped child is gone; a zombie is not running
        return stat.read().split()[2] != "Z"


def test_the_viewers_files_are_fetched_once_and_the_cli_is_stopped_at_once() -> None:
    assets = ViewerAssets()
    started: list[int] = []
    start = assets._start

    def recording_start() -> str:
        base = start()
        assert assets.process is not None
        started.append(assets.process.pid)
        return base

    assets._start = recording_start  # type: ignore[method-assign]
    js, js_type = assets.file("re_viewer.js")
    assert len(js) > 100_000 and "javascript" in js_type
    [pid] = started
    assert assets.process is None and not _alive(pid)  # stopped as soon as it had given the files
    wasm, wasm_type = assets.file("re_viewer_bg.wasm")  # kept from the one fetch: no second CLI
    assert wasm[:4] == b"\0asm" and wasm_type == "application/wasm" and started == [pid]
    with pytest.raises(ViewerError, match="no viewer file"):
        assets.file("../summary.json")
