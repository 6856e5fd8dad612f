"""Each network's router (TLS with client certificates, the link's access control), in process:
the bridge's certificate may carry the link's keys in and out; another certificate of the same CA
joins but can neither publish on them nor read them; a client in clear or of another CA cannot
even join."""

from __future__ import annotations

import json
import socket
import threading
import time

import pytest
import zenoh

from shared import keys
from shared.bus import BusError, router_config, session_config, transport_of
from shared.tls import Identity, issue, load_identity, make_pki

# what the bridge publishes into each network, and what the router publishes for it (docs/contracts.md)
INTO = {"flight": [keys.UPLINK], "ground": [keys.DOWNLINK, keys.LINK_COUNTERS]}
OUT_OF = {"flight": [keys.DOWNLINK], "ground": [keys.UPLINK]}
LINK_KEYS = [keys.UPLINK, keys.DOWNLINK, keys.LINK_COUNTERS]


@pytest.fixture(scope="module")
def tls(tmp_path_factory):
    base = tmp_path_factory.mktemp("keys")
    tls = make_pki(base / "tls")
    issue(tls, "intruder", "r2-intruder")  # the mission's CA, another name
    make_pki(base / "other")  # the bridge's name, another CA
    return tls


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Heard:
    """Payloads arriving on some keys of a session (callbacks only append)."""

    def __init__(self, session: zenoh.Session, key_exprs: list[str]) -> None:
        self._lock = threading.Lock()
        self.items: list[tuple[str, bytes]] = []
        self._subs = [session.declare_subscriber(k, self._add) for k in key_exprs]

    def _add(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.items.append((str(sample.key_expr), sample.payload.to_bytes()))

    def of(self, key: str) -> list[bytes]:
        with self._lock:
            return [p for k, p in self.items if k == key]


def wait_for(predicate, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def client(endpoint: str, identity=None, mode: str = "client", timeout_ms: int = 5000) -> zenoh.Session:
    config = session_config(connect=[endpoint], tls=identity)
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", "[]")
    if mode == "client":  # a client's open fails when it cannot join in this time
        config.insert_json5("connect/timeout_ms", str(timeout_ms))
    return zenoh.open(config)


@pytest.mark.parametrize("network", ["flight", "ground"])
def test_only_the_bridge_carries_the_link_keys(tls, network):
    endpoint = f"tls/127.0.0.1:{free_port()}"
    config = router_config(None, network=network, tls=load_identity(tls, network), listen=[endpoint])
    assert transport_of(config) == {"mode": "router", "listen": [endpoint], "tls": True, "mtls": True,
                                    "access_control": True}
    sessions = [router := zenoh.open(config)]
    try:
        at_router = Heard(router, INTO[network])
        router_pubs = {k: router.declare_publisher(k) for k in OUT_OF[network]}
        sessions.append(bridge := client(endpoint, load_identity(tls, "link-bridge"), mode="peer"))
        sessions.append(intruder := client(endpoint, load_identity(tls, "intruder")))
        sessions.append(listener := client(endpoint, load_identity(tls, "intruder")))
        at_bridge = Heard(bridge, OUT_OF[network])
        overheard = Heard(listener, LINK_KEYS)
        bridge_pubs = {k: bridge.declare_publisher(k) for k in INTO[network]}
        assert wait_for(lambda: all(p.matching_status.matching for p in [*router_pubs.values(), *bridge_pubs.values()]))

        for key in LINK_KEYS:  # the intruder joined the network, but everything it says on the link is dropped
            intruder.put(key, b"forged")
        for key, pub in bridge_pubs.items():
            pub.put(b"from the bridge")
        for key, pub in router_pubs.items():
            pub.put(b"from the router")
        assert wait_for(lambda: all(at_router.of(k) for k in INTO[network])
                        and all(at_bridge.of(k) for k in OUT_OF[network]))
        time.sleep(0.2)  # anything forged or overheard would have arrived with the genuine ones
        for key in INTO[network]:
            assert at_router.of(key) == [b"from the bridge"]
        for key in OUT_OF[network]:
            assert at_bridge.of(key) == [b"from the router"]
        assert overheard.items == []  # a passive listener hears nothing of the link, either way
        assert not intruder.declare_publisher(INTO[network][0]).matching_status.matching
    finally:
        for s in reversed(sessions):
            s.close()


def test_a_client_in_clear_or_of_another_ca_cannot_join(tls):
    port = free_port()
    router = zenoh.open(router_config(None, network="flight", tls=load_identity(tls, "flight"),
                                      listen=[f"tls/127.0.0.1:{port}"]))
    try:
        with pytest.raises(zenoh.ZError):
            client(f"tcp/127.0.0.1:{port}", timeout_ms=300)  # no TLS
        with pytest.raises(zenoh.ZError):
            other = tls.parent / "other"  # trusts the mission's CA, shows the bridge's name from another CA
            client(f"tls/127.0.0.1:{port}", Identity(tls / "ca.pem", other / "link-bridge.pem",
                                                     other / "link-bridge.key", "r2-link-bridge"), timeout_ms=300)
        bare = session_config(connect=[f"tls/127.0.0.1:{port}"])  # TLS that trusts the CA but shows no certificate
        bare.insert_json5("mode", '"client"')
        bare.insert_json5("connect/timeout_ms", "300")
        bare.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(tls / "ca.pem")))
        with pytest.raises(zenoh.ZError):
            zenoh.open(bare)
    finally:
        router.close()


def test_a_router_never_listens_in_clear(tls):
    with pytest.raises(BusError, match=r"ground router listens on TLS only \(tls/HOST:PORT\), not 'tcp/127.0.0.1:7447'"):
        router_config(None, network="ground", tls=load_identity(tls, "ground"), listen=["tcp/127.0.0.1:7447"])
    with pytest.raises(ValueError, match="no network named 'moon'"):
        router_config(None, network="moon", tls=load_identity(tls, "ground"), listen=["tls/127.0.0.1:7447"])
