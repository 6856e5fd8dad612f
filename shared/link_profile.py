"""Link profiles: what the link between ground and flight does, per direction.

A profile is a YAML file in ``ops/links/<name>.yaml`` that a user can copy and edit. The link
emulator turns it into channel models; the two ends read it only for the nominal one-way delay
and loss (expected arrival times, first RTT and loss estimates) and the contact plan, and
measure the rest.

Layout (every field optional but each direction's ``delay_s``; ``defaults`` is merged into ``up`` and ``down``, a key given in a
direction replaces the default's value as a whole)::

    description: free text
    defaults:
      delay_s: 1.28                     # fixed one-way delay, s (minutes are fine: 1338)
      jitter: {distribution: normal, scale: 0.005}   # none|uniform|normal|exponential|lognormal
      loss: {model: independent, p: 0.01}            # or a bare probability: loss: 0.01
      # loss: {model: gilbert_elliott, p_good_to_bad: 0.05, p_bad_to_good: 0.1,
      #        loss_in_good: 0.0, loss_in_bad: 0.9}
      duplicate_p: 0.0
      reorder_p: 0.0
      reorder_delay_s: 0.1              # extra delay of a reordered message
      bandwidth_bps: 2000000            # null/absent: no cap
      queue_bytes: 1048576              # bounded transmit queue (only with a bandwidth cap)
      outages:                          # loss-of-signal windows, from the origin below
        - {start_s: 60, duration_s: 60}
    outages_from: start                 # the windows' origin: the emulator's start, or
                                        # first_uplink: the first message going up (a fault
                                        # timed from the command, at any clock rate)
    contact_plan:                       # planned loss of signal, on the mission clock (s):
      - {start_s: 600, duration_s: 300} # the emulator cuts both directions then, and both
      - {start_s: 3000, duration_s: 900, every_s: 7200}   # ends know it (every_s: repeats)
    up: {}                              # ground -> flight
    down: {}                            # flight -> ground

``outages`` are unplanned: only the emulator knows them, and the two ends find them by hearing
nothing (:mod:`shared.outage`). The ``contact_plan`` is planned: the ends hold what they would
send until a planned gap ends instead of sending into it.

A broken profile raises :class:`ProfileError` naming the file and the field; nothing is
half-applied. This module imports nothing of ours but ``shared``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shared import values
from shared.errors import FileFieldError, in_file, read_yaml
from shared.outage import ContactPlan, PlannedGap

__all__ = [
    "ProfileError",
    "Jitter",
    "Loss",
    "Outage",
    "DirectionProfile",
    "LinkProfile",
    "load_profile",
    "parse_profile",
    "profile_names",
    "LINKS_DIR",
    "OUTAGE_ORIGINS",
]

LINKS_DIR = Path(__file__).resolve().parents[1] / "ops" / "links"
JITTER_DISTRIBUTIONS = ("none", "uniform", "normal", "exponential", "lognormal")
LOSS_MODELS = ("independent", "gilbert_elliott")
DEFAULT_QUEUE_BYTES = 1 << 20
_DIRECTION_KEYS = {
    "delay_s",
    "jitter",
    "loss",
    "duplicate_p",
    "reorder_p",
    "reorder_delay_s",
    "bandwidth_bps",
    "queue_bytes",
    "outages",
}
_TOP_KEYS = {"description", "defaults", "up", "down", "outages_from", "contact_plan"}
OUTAGE_ORIGINS = ("start", "first_uplink")


class ProfileError(FileFieldError):
    """A link profile that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Jitter:
    """Random delay added to the fixed delay. ``uniform``: U(-scale, +scale); ``normal``:
    N(0, scale); ``exponential``: mean ``scale`` (always late); ``lognormal``: median ``scale``,
    log-standard deviation ``sigma`` (always late, heavy tail). The total delay is never < 0."""

    distribution: str = "none"
    scale: float = 0.0
    sigma: float = 0.5

    @property
    def mean_s(self) -> float:
        """Mean added delay (before clamping at zero total delay)."""
        if self.distribution == "exponential":
            return self.scale
        if self.distribution == "lognormal":
            return self.scale * math.exp(self.sigma**2 / 2)
        return 0.0


@dataclass(frozen=True)
class Loss:
    """Independent loss (``p``) or a two-state Gilbert-Elliott chain stepped per message."""

    model: str = "independent"
    p: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_in_good: float = 0.0
    loss_in_bad: float = 1.0

    @property
    def stationary_bad(self) -> float:
        """Long-run fraction of messages sent in the bad state."""
        total = self.p_good_to_bad + self.p_bad_to_good
        return self.p_good_to_bad / total if total > 0 else 0.0

    @property
    def nominal(self) -> float:
        """Long-run loss probability of a message."""
        if self.model == "independent":
            return self.p
        bad = self.stationary_bad
        return (1.0 - bad) * self.loss_in_good + bad * self.loss_in_bad


@dataclass(frozen=True)
class Outage:
    """A loss-of-signal window, relative to the emulator's start (mission seconds)."""

    start_s: float
    duration_s: float

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class DirectionProfile:
    """What one direction of the link does to each message."""

    delay_s: float = 0.0
    jitter: Jitter = field(default_factory=Jitter)
    loss: Loss = field(default_factory=Loss)
    duplicate_p: float = 0.0
    reorder_p: float = 0.0
    reorder_delay_s: float = 0.1
    bandwidth_bps: float | None = None
    queue_bytes: int = DEFAULT_QUEUE_BYTES
    outages: tuple[Outage, ...] = ()

    @property
    def nominal_loss(self) -> float:
        """Long-run loss probability from the loss model (outages and queue drops excluded)."""
        return self.loss.nominal

    @property
    def nominal_delay_s(self) -> float:
        """Fixed delay plus mean jitter (serialization time excluded)."""
        return self.delay_s + self.jitter.mean_s


@dataclass(frozen=True)
class LinkProfile:
    """Both directions of a link; ``up`` is ground -> flight, ``down`` flight -> ground."""

    name: str
    source: str
    up: DirectionProfile
    down: DirectionProfile
    description: str = ""
    outages_from: str = "start"  # one of OUTAGE_ORIGINS
    contact_plan: ContactPlan = field(default_factory=ContactPlan)

    @property
    def rtt_s(self) -> float:
        """Nominal round trip: up then down."""
        return self.up.nominal_delay_s + self.down.nominal_delay_s

    @property
    def nominal_loss(self) -> float:
        """Mean of the two directions' long-run loss probabilities (see ``up``/``down``)."""
        return (self.up.nominal_loss + self.down.nominal_loss) / 2

    def direction(self, name: str) -> DirectionProfile:
        if name not in ("up", "down"):
            raise KeyError(f"direction must be 'up' or 'down', got {name!r}")
        return self.up if name == "up" else self.down


def profile_names() -> list[str]:
    """Names of the profiles shipped in ``ops/links``."""
    return sorted(p.stem for p in LINKS_DIR.glob("*.yaml"))


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    looks_like_path = (
        isinstance(name_or_path, Path) or "/" in text or text.endswith((".yaml", ".yml"))
    )
    if looks_like_path:
        return Path(text)
    path = LINKS_DIR / f"{text}.yaml"
    if not path.is_file():
        raise ProfileError(
            text, "profile", f"no profile named {text!r} in {LINKS_DIR}; known: {profile_names()}"
        )
    return path


def load_profile(name_or_path: str | Path) -> LinkProfile:
    """A shipped profile by name (``ops/links/<name>.yaml``) or any profile file by path."""
    path = _resolve(name_or_path)
    return parse_profile(read_yaml(path, ProfileError), name=path.stem, source=str(path))


def parse_profile(data: Any, *, name: str, source: str = "<memory>") -> LinkProfile:
    """Validate a profile's parsed YAML; raises :class:`ProfileError` on the first fault."""
    with in_file(source, ProfileError):
        return _profile(data, name, source)


def _profile(data: Any, name: str, source: str) -> LinkProfile:
    if data is None:
        values.fail("(top level)", "the file is empty; a profile gives at least each direction's delay_s")
    values.known(values.mapping(data, "(top level)"), _TOP_KEYS)
    description = values.text(data.get("description", ""), "description", empty=True)
    outages_from = values.choice(data.get("outages_from", "start"), "outages_from", OUTAGE_ORIGINS)
    defaults = values.mapping(data.get("defaults", {}) or {}, "defaults")
    values.known(defaults, _DIRECTION_KEYS, "defaults.")
    directions = {}
    for direction in ("up", "down"):
        own = values.mapping(data.get(direction, {}) or {}, direction)
        values.known(own, _DIRECTION_KEYS, f"{direction}.")
        merged = {**defaults, **own}
        # Name a fault by where the user wrote it: the direction, or the defaults section.
        origin = {key: (direction if key in own else "defaults") for key in merged}
        directions[direction] = _direction(merged, origin)
    for direction in ("up", "down"):  # after the fields that are there: a fault written is named first
        if "delay_s" not in {**defaults, **(data.get(direction) or {})}:
            values.fail(f"{direction}.delay_s", "missing (give it under defaults or under the direction)")
    return LinkProfile(
        name=name, source=source, up=directions["up"], down=directions["down"],
        description=description.strip(), outages_from=outages_from,
        contact_plan=_contact_plan(data.get("contact_plan")),
    )


def _direction(raw: dict[str, Any], origin: dict[str, str]) -> DirectionProfile:
    def where(key: str) -> str:
        return f"{origin.get(key, 'defaults')}.{key}"

    bandwidth = raw.get("bandwidth_bps")
    if bandwidth is not None:
        bandwidth = values.number(bandwidth, where("bandwidth_bps"), low=0.0, open_low=True)
    return DirectionProfile(
        delay_s=values.number(raw.get("delay_s", 0.0), where("delay_s"), low=0.0),
        jitter=_jitter(raw.get("jitter"), where("jitter")),
        loss=_loss(raw.get("loss"), where("loss")),
        duplicate_p=_probability(raw.get("duplicate_p", 0.0), where("duplicate_p")),
        reorder_p=_probability(raw.get("reorder_p", 0.0), where("reorder_p")),
        reorder_delay_s=values.number(raw.get("reorder_delay_s", 0.1), where("reorder_delay_s"), low=0.0),
        bandwidth_bps=bandwidth,
        queue_bytes=values.integer(raw.get("queue_bytes", DEFAULT_QUEUE_BYTES), where("queue_bytes"), low=1),
        outages=_outages(raw.get("outages"), where("outages")),
    )


def _jitter(raw: Any, where: str) -> Jitter:
    if raw is None:
        return Jitter()
    values.known(values.mapping(raw, where), {"distribution", "scale", "sigma"}, f"{where}.")
    dist = values.choice(raw.get("distribution", "none"), f"{where}.distribution", JITTER_DISTRIBUTIONS)
    scale = values.number(raw.get("scale", 0.0), f"{where}.scale", low=0.0)
    sigma = values.number(raw.get("sigma", 0.5), f"{where}.sigma", low=0.0)
    if dist != "none" and scale == 0.0:
        values.fail(f"{where}.scale", f"a {dist} jitter needs a scale > 0")
    return Jitter(distribution=dist, scale=scale, sigma=sigma)


def _loss(raw: Any, where: str) -> Loss:
    if raw is None:
        return Loss()
    if not isinstance(raw, dict):
        return Loss(p=_probability(raw, where))
    model = values.choice(raw.get("model", "independent"), f"{where}.model", LOSS_MODELS)
    if model == "independent":
        values.known(raw, {"model", "p"}, f"{where}.")
        return Loss(p=_probability(raw.get("p", 0.0), f"{where}.p"))
    keys = ("p_good_to_bad", "p_bad_to_good", "loss_in_good", "loss_in_bad")
    values.known(raw, {"model", *keys}, f"{where}.")
    missing = [k for k in keys if k not in raw]
    if missing:
        values.fail(f"{where}.{missing[0]}", "required by the gilbert_elliott model")
    chain = {k: _probability(raw[k], f"{where}.{k}") for k in keys}
    if chain["p_bad_to_good"] == 0.0:
        values.fail(f"{where}.p_bad_to_good", "must be > 0 (else the bad state never ends)")
    return Loss(model=model, **chain)


def _windows(raw: Any, where: str, keys: set[str], shape: str) -> list[tuple[str, dict[str, Any], float, float]]:
    """Each window's path, fields, start and duration (> 0): outages and the contact plan's gaps."""
    if raw is None:
        return []
    if not isinstance(raw, list):
        values.fail(where, f"must be a list of {shape}")
    out = []
    for i, item in enumerate(raw):
        here = f"{where}[{i}]"
        values.known(values.mapping(item, here), keys, f"{here}.")
        start = values.number(values.required(item, "start_s", f"{here}."), f"{here}.start_s", low=0.0)
        duration = values.number(values.required(item, "duration_s", f"{here}."), f"{here}.duration_s",
                                 low=0.0, open_low=True)
        out.append((here, item, start, duration))
    return out


def _outages(raw: Any, where: str) -> tuple[Outage, ...]:
    outages = [Outage(start, duration) for _, _, start, duration in _windows(raw, where, {"start_s", "duration_s"},
                                                                        "{start_s, duration_s}")]
    return tuple(sorted(outages, key=lambda o: o.start_s))


def _contact_plan(raw: Any) -> ContactPlan:
    gaps = []
    for here, item, start, duration in _windows(raw, "contact_plan", {"start_s", "duration_s", "every_s"},
                                                "{start_s, duration_s[, every_s]}"):
        every = item.get("every_s")
        if every is not None:
            every = values.number(every, f"{here}.every_s", low=0.0, open_low=True)
            if every <= duration:
                values.fail(f"{here}.every_s", f"must be > duration_s ({duration:g}), else the link is never up")
        gaps.append(PlannedGap(start, duration, every))
    return ContactPlan(tuple(sorted(gaps, key=lambda g: g.start_s)))


def _probability(value: Any, where: str) -> float:
    return values.number(value, where, low=0.0, high=1.0, hint="a probability")
