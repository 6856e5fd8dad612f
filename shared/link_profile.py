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


from shared.errors import FileFieldError, read_yaml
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
    if data is None:
        raise ProfileError(source, "(top level)", "the file is empty; a profile gives at least each direction's delay_s")
    _require_map(data, source, "(top level)")
    _refuse_unknown(data, _TOP_KEYS, source, "")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ProfileError(source, "description", "must be text")
    outages_from = data.get("outages_from", "start")
    if outages_from not in OUTAGE_ORIGINS:
        raise ProfileError(source, "outages_from", f"must be one of {OUTAGE_ORIGINS}, got {outages_from!r}")
    defaults = data.get("defaults", {}) or {}
    _require_map(defaults, source, "defaults")
    _refuse_unknown(defaults, _DIRECTION_KEYS, source, "defaults.")
    directions = {}
    for direction in ("up", "down"):
        own = data.get(direction, {}) or {}
        _require_map(own, source, direction)
        _refuse_unknown(own, _DIRECTION_KEYS, source, f"{direction}.")
        merged = {**defaults, **own}
        # Name a fault by where the user wrote it: the direction, or the defaults section.
        origin = {key: (direction if key in own else "defaults") for key in merged}
        directions[direction] = _direction(merged, origin, source)
    for direction in ("up", "down"):  # after the fields that are there: a fault written is named first
        if "delay_s" not in {**defaults, **(data.get(direction) or {})}:
            raise ProfileError(source, f"{direction}.delay_s", "missing (give it under defaults or under the direction)")
    return LinkProfile(
        name=name, source=source, up=directions["up"], down=directions["down"],
        description=description.strip(), outages_from=outages_from,
        contact_plan=_contact_plan(data.get("contact_plan"), source),
    )


def _direction(raw: dict[str, Any], origin: dict[str, str], source: str) -> DirectionProfile:
    def where(key: str) -> str:
        return f"{origin.get(key, 'defaults')}.{key}"

    bandwidth = raw.get("bandwidth_bps")
    if bandwidth is not None:
        bandwidth = _number(bandwidth, source, where("bandwidth_bps"), low=0.0, open_low=True)
    queue = raw.get("queue_bytes", DEFAULT_QUEUE_BYTES)
    if isinstance(queue, bool) or not isinstance(queue, int) or queue <= 0:
        raise ProfileError(source, where("queue_bytes"), f"must be a positive integer, got {queue!r}")
    return DirectionProfile(
        delay_s=_number(raw.get("delay_s", 0.0), source, where("delay_s"), low=0.0),
        jitter=_jitter(raw.get("jitter"), source, where("jitter")),
        loss=_loss(raw.get("loss"), source, where("loss")),
        duplicate_p=_prob(raw.get("duplicate_p", 0.0), source, where("duplicate_p")),
        reorder_p=_prob(raw.get("reorder_p", 0.0), source, where("reorder_p")),
        reorder_delay_s=_number(
            raw.get("reorder_delay_s", 0.1), source, where("reorder_delay_s"), low=0.0
        ),
        bandwidth_bps=bandwidth,
        queue_bytes=queue,
        outages=_outages(raw.get("outages"), source, where("outages")),
    )


def _jitter(raw: Any, source: str, where: str) -> Jitter:
    if raw is None:
        return Jitter()
    _require_map(raw, source, where)
    _refuse_unknown(raw, {"distribution", "scale", "sigma"}, source, f"{where}.")
    dist = raw.get("distribution", "none")
    if dist not in JITTER_DISTRIBUTIONS:
        raise ProfileError(
            source, f"{where}.distribution", f"must be one of {JITTER_DISTRIBUTIONS}, got {dist!r}"
        )
    scale = _number(raw.get("scale", 0.0), source, f"{where}.scale", low=0.0)
    sigma = _number(raw.get("sigma", 0.5), source, f"{where}.sigma", low=0.0)
    if dist != "none" and scale == 0.0:
        raise ProfileError(source, f"{where}.scale", f"a {dist} jitter needs a scale > 0")
    return Jitter(distribution=dist, scale=scale, sigma=sigma)


def _loss(raw: Any, source: str, where: str) -> Loss:
    if raw is None:
        return Loss()
    if not isinstance(raw, dict):
        return Loss(p=_prob(raw, source, where))
    model = raw.get("model", "independent")
    if model not in LOSS_MODELS:
        raise ProfileError(source, f"{where}.model", f"must be one of {LOSS_MODELS}, got {model!r}")
    if model == "independent":
        _refuse_unknown(raw, {"model", "p"}, source, f"{where}.")
        return Loss(p=_prob(raw.get("p", 0.0), source, f"{where}.p"))
    keys = ("p_good_to_bad", "p_bad_to_good", "loss_in_good", "loss_in_bad")
    _refuse_unknown(raw, {"model", *keys}, source, f"{where}.")
    missing = [k for k in keys if k not in raw]
    if missing:
        raise ProfileError(source, f"{where}.{missing[0]}", "required by the gilbert_elliott model")
    values = {k: _prob(raw[k], source, f"{where}.{k}") for k in keys}
    if values["p_bad_to_good"] == 0.0:
        raise ProfileError(
            source, f"{where}.p_bad_to_good", "must be > 0 (else the bad state never ends)"
        )
    return Loss(model=model, **values)


def _outages(raw: Any, source: str, where: str) -> tuple[Outage, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ProfileError(source, where, "must be a list of {start_s, duration_s}")
    outages = []
    for i, item in enumerate(raw):
        here = f"{where}[{i}]"
        _require_map(item, source, here)
        _refuse_unknown(item, {"start_s", "duration_s"}, source, f"{here}.")
        for key in ("start_s", "duration_s"):
            if key not in item:
                raise ProfileError(source, f"{here}.{key}", "required")
        start = _number(item["start_s"], source, f"{here}.start_s", low=0.0)
        duration = _number(item["duration_s"], source, f"{here}.duration_s", low=0.0, open_low=True)
        outages.append(Outage(start, duration))
    return tuple(sorted(outages, key=lambda o: o.start_s))


def _contact_plan(raw: Any, source: str) -> ContactPlan:
    if raw is None:
        return ContactPlan()
    if not isinstance(raw, list):
        raise ProfileError(source, "contact_plan", "must be a list of {start_s, duration_s[, every_s]}")
    gaps = []
    for i, item in enumerate(raw):
        here = f"contact_plan[{i}]"
        _require_map(item, source, here)
        _refuse_unknown(item, {"start_s", "duration_s", "every_s"}, source, f"{here}.")
        for key in ("start_s", "duration_s"):
            if key not in item:
                raise ProfileError(source, f"{here}.{key}", "required")
        start = _number(item["start_s"], source, f"{here}.start_s", low=0.0)
        duration = _number(item["duration_s"], source, f"{here}.duration_s", low=0.0, open_low=True)
        every = item.get("every_s")
        if every is not None:
            every = _number(every, source, f"{here}.every_s", low=0.0, open_low=True)
            if every <= duration:
                raise ProfileError(
                    source, f"{here}.every_s", f"must be > duration_s ({duration:g}), else the link is never up"
                )
        gaps.append(PlannedGap(start, duration, every))
    return ContactPlan(tuple(sorted(gaps, key=lambda g: g.start_s)))


def _number(value: Any, source: str, where: str, *, low: float, open_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProfileError(source, where, f"must be a finite number, got {value!r}")
    if value < low or (open_low and value == low):
        bound = f"> {low:g}" if open_low else f">= {low:g}"
        raise ProfileError(source, where, f"must be {bound}, got {value!r}")
    return float(value)


def _prob(value: Any, source: str, where: str) -> float:
    p = _number(value, source, where, low=0.0)
    if p > 1.0:
        raise ProfileError(source, where, f"must be a probability in [0, 1], got {value!r}")
    return p


def _require_map(value: Any, source: str, where: str) -> None:
    if not isinstance(value, dict):
        raise ProfileError(source, where, f"must be a mapping, got {type(value).__name__}")


def _refuse_unknown(value: dict, allowed: set[str], source: str, prefix: str) -> None:
    for key in value:
        if key not in allowed:
            raise ProfileError(
                source, f"{prefix}{key}", f"unknown field (allowed: {', '.join(sorted(allowed))})"
            )
