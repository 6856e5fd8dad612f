"""Opening a Zenoh session from a configuration file, with endpoint overrides.

Every process of the project opens its session here, so that no one forgets to switch off
multicast and gossip scouting (slow or broken in containers, and gossip could let the ground
and flight networks discover each other around the link emulator)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import zenoh


def session_config(
    config_path: str | Path | None = None,
    *,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
) -> zenoh.Config:
    """A peer-mode config: the file's settings, then explicit endpoints, scouting off."""
    config = zenoh.Config.from_file(str(config_path)) if config_path else zenoh.Config()
    config.insert_json5("mode", '"peer"')
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    return config


def open_session(
    config_path: str | Path | None = None,
    *,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
) -> zenoh.Session:
    """Open a Zenoh session (a few ms on loopback)."""
    return zenoh.open(session_config(config_path, listen=listen, connect=connect))
