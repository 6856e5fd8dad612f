"""Who may do what on each Zenoh network: zenoh's ``access_control`` for the two routers.

On each network the router's own process (flight, or the ground station) is the only local
application, and the link bridge is the only thing that may join it. The bridge, known by its
certificate's common name (mutual TLS, :mod:`shared.tls`), may publish what it carries *into*
the network and subscribe to what it carries *out*; the router sends it just those. Everything
else is denied to everyone: another process, even one holding a certificate of the mission's
CA, can neither publish on the link's keys nor read them. (The router's own session is not a
transport: the access control filters what crosses the network, not the process itself.)
"""

from __future__ import annotations

from typing import Any

from shared import keys
from shared.tls import BRIDGE, COMMON_NAMES

__all__ = ["NETWORKS", "INTO", "OUT_OF", "access_control"]

NETWORKS = ("ground", "flight")
# what the bridge publishes on a network, and what it subscribes to there
INTO = {"flight": (keys.UPLINK,), "ground": (keys.DOWNLINK, keys.LINK_COUNTERS)}
OUT_OF = {"flight": (keys.DOWNLINK,), "ground": (keys.UPLINK,)}


def access_control(network: str) -> dict[str, Any]:
    """The ``access_control`` section of ``network``'s router (default deny)."""
    if network not in NETWORKS:
        raise ValueError(f"no network named {network!r}: the networks are {', '.join(NETWORKS)}")
    into, out_of = list(INTO[network]), list(OUT_OF[network])
    rules = [
        # the bridge's publications come in; our subscriptions to them go out to it
        {"id": "bridge-publishes", "messages": ["put"], "flows": ["ingress"], "permission": "allow",
         "key_exprs": into},
        {"id": "bridge-is-told-of-subscribers", "messages": ["declare_subscriber"], "flows": ["egress"],
         "permission": "allow", "key_exprs": into},
        # the bridge's subscriptions come in; our publications on them go out to it
        {"id": "bridge-subscribes", "messages": ["declare_subscriber"], "flows": ["ingress"], "permission": "allow",
         "key_exprs": out_of},
        {"id": "bridge-receives", "messages": ["put"], "flows": ["egress"], "permission": "allow",
         "key_exprs": out_of},
    ]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{"id": "link-bridge", "cert_common_names": [COMMON_NAMES[BRIDGE]], "link_protocols": ["tls"]}],
        "policies": [{"id": "only-the-bridge", "rules": [r["id"] for r in rules], "subjects": ["link-bridge"]}],
    }
