"""Opening a Zenoh session from a configuration file, with endpoint overrides.

Every process of the project opens its session here, so that no one forgets to switch off
multicast and gossip scouting (slow or broken in containers, and gossip could let the ground
and flight networks discover each other around the link emulator).

Each network runs behind a router (:func:`router_config`: the flight process's session on the
flight network, the ground station's on the ground network) that listens on TLS only, requires
the client's certificate and enforces :func:`shared.access.access_control`; the link bridge
connects to both with its own certificate (:func:`session_config` with ``tls``).
:func:`transport_of` says what a configuration actually sets, for the run's summary."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import zenoh

from shared.access import access_control
from shared.tls import Identity

__all__ = ["BusError", "session_config", "open_session", "router_config", "transport_of"]

_TLS = "transport/link/tls"


class BusError(ValueError):
    """A session that would not be what its network needs (e.g. a router listening in clear)."""


def session_config(
    config_path: str | Path | None = None,
    *,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    tls: Identity | None = None,
) -> zenoh.Config:
    """The file's settings (default: a peer), then explicit endpoints, scouting off; with
    ``tls``, its CA is trusted and its certificate is presented on every TLS link, listening
    or connecting (mutual TLS)."""
    config = zenoh.Config.from_file(str(config_path)) if config_path else zenoh.Config()
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    # without scouting there is nothing to wait for: a router's or a peer's open would otherwise
    # sleep the scouting delay (500 ms) before returning
    config.insert_json5("scouting/delay", "0")
    if tls is not None:
        for field, path in (("root_ca_certificate", tls.ca), ("listen_certificate", tls.certificate),
                            ("listen_private_key", tls.private_key), ("connect_certificate", tls.certificate),
                            ("connect_private_key", tls.private_key)):
            config.insert_json5(f"{_TLS}/{field}", json.dumps(str(path)))
        config.insert_json5(f"{_TLS}/enable_mtls", "true")
    return config


def open_session(
    config_path: str | Path | None = None,
    *,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    tls: Identity | None = None,
) -> zenoh.Session:
    """Open a Zenoh session (a few ms on loopback)."""
    return zenoh.open(session_config(config_path, listen=listen, connect=connect, tls=tls))


def router_config(
    config_path: str | Path | None,
    *,
    network: str,
    tls: Identity,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
) -> zenoh.Config:
    """The router of ``network``: TLS-only listeners with client certificates required, and
    the network's access control. A listener in clear is refused (BusError)."""
    config = session_config(config_path, listen=listen, connect=connect, tls=tls)
    config.insert_json5("mode", '"router"')
    config.insert_json5("access_control", json.dumps(access_control(network)))
    endpoints = _listen_endpoints(config)
    if not endpoints:
        raise BusError(f"the {network} router has no listen endpoint (give --listen tls/HOST:PORT)")
    for endpoint in endpoints:
        if not endpoint.startswith("tls/"):
            raise BusError(f"the {network} router listens on TLS only (tls/HOST:PORT), not {endpoint!r}")
    return config


def transport_of(config: zenoh.Config) -> dict[str, Any]:
    """What ``config`` sets for its network: mode, listeners, whether every listener is TLS with
    client certificates required, whether access control denies by default."""
    mode = json.loads(config.get_json("mode"))
    endpoints = _listen_endpoints(config)
    tls = {field: json.loads(config.get_json(f"{_TLS}/{field}"))
           for field in ("root_ca_certificate", "listen_certificate", "listen_private_key", "enable_mtls")}
    acl = json.loads(config.get_json("access_control"))
    return {
        "mode": mode,
        "listen": endpoints,
        "tls": bool(endpoints) and all(e.startswith("tls/") for e in endpoints)
        and all(tls[f] for f in ("root_ca_certificate", "listen_certificate", "listen_private_key")),
        "mtls": bool(tls["enable_mtls"]),
        "access_control": bool(acl.get("enabled")) and acl.get("default_permission") == "deny",
    }


def _listen_endpoints(config: zenoh.Config) -> list[str]:
    endpoints = json.loads(config.get_json("listen/endpoints"))
    if isinstance(endpoints, dict):  # zenoh's default: one list per mode
        endpoints = endpoints.get(json.loads(config.get_json("mode")), [])
    return list(endpoints)
