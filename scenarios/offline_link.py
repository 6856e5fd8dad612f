"""The flight's delivery endpoint with no link behind it, for missions run in-process (replays,
the dynamics benchmark, in-process tests) that look only at what the flight was asked to send."""

from __future__ import annotations

from pathlib import Path

from shared.auth import generate_key, load_keys
from shared.clock import Clock
from shared.delivery import Endpoint
from shared.seal import LinkSeal
from shared.store import Store

__all__ = ["offline_endpoint"]


def offline_endpoint(run_dir: Path, clock: Clock) -> Endpoint:
    """The flight's endpoint, sealed like any other under a key of ``run_dir/link-keys`` (made on
    first use), its sends going nowhere."""
    keys = run_dir / "link-keys"
    if not (keys.is_dir() and load_keys(keys)):
        generate_key(keys, "link")
    return Endpoint("f", "g", Store(run_dir / "flight.db"), clock, lambda _b: None, seal=LinkSeal.load(keys, "f"))
