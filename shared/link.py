"""One end of the link on its Zenoh network: a delivery endpoint whose bundles go out on one
key and come in on the other, sealed with the side's :class:`shared.seal.LinkSeal`. Ground and
flight both wire themselves through here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from shared.clock import Clock
from shared.delivery import DeliveryOutcome, Endpoint
from shared.link_profile import LinkProfile
from shared.outage import LEADING_DIRECTION
from shared.seal import LinkSeal
from shared.store import Store

__all__ = ["LinkEnd", "open_link_end", "DEFAULT_RTT_S"]

DEFAULT_RTT_S = 1.0  # RTT seed without a profile: the estimate converges from the first acks


@dataclass
class LinkEnd:
    """What a process holds for its end of the link; ``close()`` in reverse order."""

    session: zenoh.Session
    endpoint: Endpoint
    publisher: zenoh.Publisher
    keep: list[Any]

    def peer_present(self) -> bool:
        """Whether something on our network (the link emulator) subscribes to what we send."""
        try:
            return bool(self.publisher.matching_status.matching)
        except zenoh.ZError:
            return False

    def close(self) -> None:
        self.endpoint.stop()
        for item in reversed(self.keep):
            try:
                item.undeclare()
            except zenoh.ZError:
                pass
        self.session.close()
        self.endpoint.store.close()
        self.endpoint.seal.close()


def open_link_end(
    session: zenoh.Session,
    *,
    name: str,
    peer: str,
    out_key: str,
    in_key: str,
    store: Store,
    seal: LinkSeal,
    clock: Clock,
    profile: LinkProfile | None,
    outbound: str,
    on_outcome: Callable[[DeliveryOutcome], None] | None = None,
) -> LinkEnd:
    """Publisher, endpoint and subscriber, in the order that loses nothing. ``outbound`` is
    ``"up"`` or ``"down"``: which direction of the profile this end sends on (for its seeds)."""
    publisher = session.declare_publisher(
        out_key, congestion_control=zenoh.CongestionControl.BLOCK, reliability=zenoh.Reliability.RELIABLE,
    )
    inbound = "down" if outbound == "up" else "up"
    endpoint = Endpoint(
        name, peer, store, clock, lambda raw: publisher.put(raw), seal=seal,
        rtt_seed=profile.rtt_s if profile else DEFAULT_RTT_S,
        loss_out_seed=profile.direction(outbound).nominal_loss if profile else 0.0,
        loss_in_seed=profile.direction(inbound).nominal_loss if profile else 0.0,
        on_outcome=on_outcome, contact_plan=profile.contact_plan if profile else None,
        leads=outbound == LEADING_DIRECTION,
    )
    subscriber = session.declare_subscriber(in_key, lambda sample: endpoint.receive(sample.payload.to_bytes()))
    endpoint.start()
    return LinkEnd(session, endpoint, publisher, [publisher, subscriber])


def store_path(run_dir: Path, side: str) -> Path:
    """Where each side keeps its delivery database in a run folder."""
    return Path(run_dir) / f"{side}.db"
