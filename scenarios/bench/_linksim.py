"""In-process link harness (delivery tests and ``scenarios bench link``): two delivery
endpoints joined by the link emulator's channel model, on a ManualClock, each with its real
seal under a key of ``<folder>/link-keys`` (made on first use, its state kept there).

The loop jumps the clock from event to event (the next copy to send, the next arrival, the
next timer), so minutes of mission time with thousands of bundles run in a fraction of a
second, deterministically."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from link_emulator.channel import Channel
from shared.auth import generate_key, load_keys
from shared.clock import ManualClock
from shared.delivery import Delivery, DeliveryOutcome, Endpoint
from shared.link_profile import DirectionProfile, LinkProfile
from shared.outage import LEADING_DIRECTION
from shared.seal import LinkSeal
from shared.store import Store


class LinkSim:
    def __init__(self, profile: LinkProfile, folder: Path, *, seed: int = 1, start: float = 1000.0,
                 keys_dir: Path | None = None) -> None:
        self.clock = ManualClock(start)
        self.profile = profile
        self.folder = folder
        self.seed = seed
        self.up = Channel(profile.up, self.clock, f"{seed}:up", contact_plan=profile.contact_plan)
        self.down = Channel(profile.down, self.clock, f"{seed}:down", contact_plan=profile.contact_plan)
        self.outcomes: dict[str, list[DeliveryOutcome]] = {"g": [], "f": []}
        self.received: dict[str, list[Delivery]] = {"g": [], "f": []}
        self.auto_consume = {"g": True, "f": True}  # False: the test's own application consumes
        self.keys_dir = keys_dir or folder / "link-keys"  # another run under the same key: the same folder
        if not (self.keys_dir.is_dir() and load_keys(self.keys_dir)):
            generate_key(self.keys_dir, "link")
        self.ground = self.make("g")
        try:
            self.flight = self.make("f")
        except BaseException:
            self.ground.store.close()
            self.ground.seal.close()
            raise

    def make(self, name: str) -> Endpoint:
        """(Re)open one side from its database, as a restarted process would."""
        ground = name == "g"
        channel = self.up if ground else self.down
        out_dir, in_dir = (self.profile.up, self.profile.down) if ground else (self.profile.down, self.profile.up)
        store, seal = Store(self.folder / f"{name}.db"), LinkSeal.load(self.keys_dir, name)
        try:
            return Endpoint(
                name, "f" if ground else "g", store, self.clock, lambda raw: channel.offer(raw), seal=seal,
                rtt_seed=self.profile.rtt_s, loss_out_seed=out_dir.nominal_loss, loss_in_seed=in_dir.nominal_loss,
                on_outcome=self.outcomes[name].append, contact_plan=self.profile.contact_plan,
                leads=("up" if ground else "down") == LEADING_DIRECTION,
            )
        except BaseException:  # e.g. a new store under a used epoch: the key is free again
            store.close()
            seal.close()
            raise

    def restart(self, name: str) -> None:
        """A SIGKILL: in-memory state gone, copies not yet sent gone; the database stays."""
        old = self.ground if name == "g" else self.flight
        old.store.close()
        old.seal.close()
        new = self.make(name)
        if name == "g":
            self.ground = new
        else:
            self.flight = new

    def close(self) -> None:
        """Both sides stopped (their key locks released: another run may use the key)."""
        for ep in (self.ground, self.flight):
            ep.store.close()
            ep.seal.close()

    def step(self, handler: dict[str, Callable[[Delivery], None]] | None = None, until: float | None = None) -> bool:
        """Process everything due now, then jump to the next event (never past ``until``);
        False when idle."""
        for raw in self.up.due():
            self.flight.receive(raw)
        for raw in self.down.due():
            self.ground.receive(raw)
        for name, ep in (("g", self.ground), ("f", self.flight)):
            ep.service()
            if self.auto_consume[name]:
                ep.consume((handler or {}).get(name) or self.received[name].append)
        times = [t for t in (
            self.ground.service(), self.flight.service(), self.up.next_due_time(), self.down.next_due_time(),
        ) if t is not None]
        if until is not None:
            times.append(max(until, self.clock.now()))
        if not times:
            return False
        nxt = min(times)
        if nxt > self.clock.now():
            self.clock.advance(nxt - self.clock.now())
        return True

    def run_until(self, done: Callable[[], bool], limit_s: float, handler: dict | None = None) -> None:
        end = self.clock.now() + limit_s
        while not done() and self.clock.now() < end:
            if not self.step(handler):
                self.clock.advance(0.01)


def direction(delay: float = 1.28, loss: float = 0.0, dup: float = 0.0, reorder: float = 0.0,
              outages: tuple = ()) -> DirectionProfile:
    from shared.link_profile import Jitter, Loss

    return DirectionProfile(
        delay_s=delay, jitter=Jitter("normal", 0.005) if delay else Jitter(), loss=Loss(p=loss),
        duplicate_p=dup, reorder_p=reorder, reorder_delay_s=0.2, outages=outages,
    )
