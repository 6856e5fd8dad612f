"""A fuzz of every parser that reads bytes from a network: the codec, the bundle framing, the
application protocol, and a delivery endpoint's whole receive path (with its SQLite store).

Inputs come from Hypothesis: raw bytes, msgpack of arbitrary nested values (integers far beyond
64 bits, NaN, deep nesting, huge maps), and mutations of valid bundles and messages (bit flips,
cuts, splices, fields replaced); each drawn input is followed by ``FANOUT - 1`` byte-level
mutants of itself from the example's own random stream (Hypothesis's drawing is the cost, the
parsers are cheap). A parser may refuse an input only with
:class:`shared.codec.DecodeError`; the endpoint must swallow anything, off the link or behind
the seal. Any other exception is a
crash, counted with one example kept for the report.
"""

from __future__ import annotations

import math
import random
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgpack
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from shared.bundle import AckBundle, DataBundle, StreamAck, decode_bundle, encode_bundle
from shared.clock import ManualClock
from shared.codec import DecodeError, unpack
from shared.delivery import Endpoint
from shared.auth import generate_key
from shared.protocol import Command, Event, HelpRequest, decode, encode
from shared.seal import LinkSeal
from shared.store import Store

__all__ = ["fuzz_parsers"]

_HUGE = st.integers(min_value=-(2**70), max_value=2**70)
_SCALAR = st.one_of(
    st.none(), st.booleans(), _HUGE, st.integers(min_value=-(2**63), max_value=2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=40), st.binary(max_size=64),
)
_VALUE = st.recursive(
    _SCALAR,
    lambda inner: st.one_of(st.lists(inner, max_size=12), st.dictionaries(st.one_of(st.text(max_size=8), _HUGE), inner,
                                                                          max_size=6)),
    max_leaves=20,
)
FANOUT = 10
# Python's own stream, seeded by Hypothesis: uniform choices (Hypothesis's favour the simplest)
_SEEDS = st.integers(min_value=0, max_value=2**63)
_EDGES = (0, 1, 2, 7, 8, 16, 255, 256, 2**31 - 1, 2**31, 2**32, 2**53, 2**63 - 1, 2**63, 2**64 - 1, -1, -(2**63))
_FIELD = st.one_of(st.sampled_from(_EDGES), st.integers(min_value=-(2**64), max_value=2**64 - 1), _SCALAR)


def _valid_samples() -> list[bytes]:
    """Well-formed bundles and messages, the seeds that mutations start from."""
    command = encode(Command("ping", {"x": 1.5}, 10.0, 600.0, "op", "dev", 3, b"\x00" * 32))
    event = encode(Event("remove_ctb", "done", 12.0, {"command": "op.3"}))
    help_request = encode(HelpRequest("h1", "a.b", "why", {"tried": []}, ["retry"], b"\xff\xd8" + b"\x00" * 200, 5.0))
    data = encode_bundle(DataBundle("g", 0, 1, 10.0, 600, 1, command))
    ack = encode_bundle(AckBundle("f", 7, 10, (StreamAck(0, 3, ((5, 6),)),)))
    return [command, event, help_request, data, ack]


@st.composite
def _mutated(draw: st.DrawFn, samples: list[bytes]) -> bytes:
    raw = bytearray(draw(st.sampled_from(samples)))
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(("flip", "cut", "insert", "splice", "field")))
        if op == "flip" and raw:
            i = draw(st.integers(0, len(raw) - 1))
            raw[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "cut" and raw:
            raw = raw[: draw(st.integers(0, len(raw) - 1))]
        elif op == "insert":
            i = draw(st.integers(0, len(raw)))
            raw[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "splice":
            raw += draw(st.sampled_from(samples))
        elif op == "field":
            try:
                fields = msgpack.unpackb(bytes(raw), raw=False, strict_map_key=False)
            except Exception:  # noqa: BLE001 - a mutation already broke it: keep the bytes
                continue
            if isinstance(fields, list) and fields:
                fields[draw(st.integers(0, len(fields) - 1))] = draw(_VALUE)
                raw = bytearray(_packed(fields))
    return bytes(raw)


@st.composite
def _shaped(draw: st.DrawFn) -> bytes:
    """A bundle of the right shape from the right source with one or two hostile values in its
    fields: what gets past the first checks and reaches the endpoint's state and its store. The
    slot and the edge value are picked uniformly (Hypothesis's own choices favour the first)."""
    rng = random.Random(draw(_SEEDS))
    kind = rng.choice((0, 1, 2))
    if kind == 2:
        fields: list[Any] = [1 << 4 | kind, "g", 7, 0, 1, 10, [[0, 3, [[5, 6]]]]]
        slots = [(2,), (3,), (4,), (5,), (6, 0, 0), (6, 0, 1), (6, 0, 2, 0, 0), (6, 0, 2, 0, 1)]
    else:
        fields = [1 << 4 | kind, "g", 0, 1, 10.0, 600, 1, 1, 0, 1, draw(st.binary(max_size=64))]
        slots = [(k,) for k in range(2, 11)]
    for _ in range(rng.randint(1, 2)):
        path = rng.choice(slots)
        target = fields
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = rng.choice(_EDGES) if rng.random() < 0.7 else draw(_FIELD)
    return _packed(fields)


def _packed(value: Any) -> bytes:
    """msgpack of the value, an integer beyond msgpack's 64 bits sent as its digits instead."""
    return msgpack.packb(_packable(value), use_bin_type=True)


def _packable(value: Any) -> Any:
    if isinstance(value, int) and not isinstance(value, bool) and not -(2**63) <= value < 2**64:
        return str(value)
    if isinstance(value, list):
        return [_packable(v) for v in value]
    if isinstance(value, dict):
        return {_packable(k): _packable(v) for k, v in value.items()}
    return value


class _Targets:
    """The parsers under test; each call returns the names of the parsers that crashed.

    The flight's endpoint takes every input twice: as bytes off the link (the seal refuses them:
    the outsider's view), and sealed by the ground's own seal (what a holder of the link's key, or
    a bug on the ground, could send: the bundle parser and the endpoint's state and store behind
    the seal)."""

    def __init__(self, folder: Path) -> None:
        keys = folder / "keys"
        generate_key(keys, "fuzz")
        self.clock = ManualClock(100.0)
        self.sent: list[bytes] = []
        self.flight_seal = LinkSeal.load(keys, "f")
        self.ground_seal = LinkSeal.load(keys, "g")
        self.endpoint = Endpoint("f", "g", Store(folder / "fuzz.db"), self.clock, self.sent.append, seal=self.flight_seal)
        self.parsers: dict[str, Callable[[bytes], Any]] = {
            "codec": unpack, "bundle": decode_bundle, "protocol": decode,
        }

    def run(self, raw: bytes) -> list[tuple[str, str]]:
        crashed = []
        for name, parse in self.parsers.items():
            try:
                parse(raw)
            except DecodeError:
                pass
            except Exception as exc:  # noqa: BLE001 - exactly what the fuzz is looking for
                crashed.append((name, f"{type(exc).__name__}: {exc}"[:200]))
        self.endpoint.receive(raw)
        self.endpoint.receive(self.ground_seal.seal(raw))
        return crashed

    def service(self) -> list[tuple[str, str]]:
        """The endpoint's turn over what it was given since the last one (one batch, as a busy link's)."""
        try:
            self.endpoint.service()
        except Exception as exc:  # noqa: BLE001
            return [("endpoint", f"{type(exc).__name__}: {exc}"[:200])]
        finally:
            self.clock.advance(0.01)
            self.sent.clear()
        return []

    def close(self) -> None:
        self.flight_seal.close()
        self.ground_seal.close()


def _mutant(raw: bytes, rng: random.Random) -> bytes:
    out = bytearray(raw)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(4)
        if op == 0 and out:
            out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
        elif op == 1 and out:
            del out[rng.randrange(len(out)):]
        elif op == 2:
            i = rng.randint(0, len(out))
            out[i:i] = rng.randbytes(rng.randint(1, 8))
        elif out:
            out[rng.randrange(len(out))] = rng.choice((0x00, 0x7F, 0xC0, 0xCF, 0xD3, 0xDC, 0xDD, 0xDE, 0xDF, 0xFF))
    return bytes(out)


def fuzz_parsers(n: int, seed: int = 0, progress: Callable[[int], None] | None = None) -> dict[str, Any]:
    """At least ``n`` inputs through every parser; returns the counts and the first crash of each kind.
    Each family of inputs gets its own share of ``n`` (Hypothesis favours a ``one_of``'s first branch)."""
    families = {
        "bytes": (st.binary(max_size=512), 0.15),
        "values": (_VALUE.map(_packed), 0.15),
        "mutants": (_mutated(_valid_samples()), 0.3),
        "shaped": (_shaped(), 0.4),
    }
    counts = {"inputs": 0, "crashes": 0}
    examples: dict[str, str] = {}
    wall0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="fuzz-") as tmp:
        targets = _Targets(Path(tmp))
        for family, (strategy, share) in families.items():

            @settings(max_examples=math.ceil(share * n / FANOUT), database=None, deadline=None,
                      phases=[Phase.generate], suppress_health_check=list(HealthCheck))
            @given(strategy, _SEEDS)
            def one(raw: bytes, mutation_seed: int) -> None:
                rng = random.Random(mutation_seed)
                crashed = []
                for variant in [raw, *(_mutant(raw, rng) for _ in range(FANOUT - 1))]:
                    counts["inputs"] += 1
                    crashed += targets.run(variant)
                for name, what in crashed + targets.service():
                    counts["crashes"] += 1
                    examples.setdefault(f"{name} ({family})", what)
                if progress:
                    progress(counts["inputs"])

            one._hypothesis_internal_use_seed = seed  # one seed, one sequence of inputs
            one()
        stats = targets.endpoint.stats()
        targets.close()
    wall = time.monotonic() - wall0
    return {
        "fuzz_inputs": counts["inputs"],
        "fuzz_crashes": counts["crashes"],
        "fuzz_crash_examples": examples,
        "fuzz_inputs_per_s": round(counts["inputs"] / wall, 1) if wall > 0 else None,
        "fuzz_endpoint_refused": {k: v for k, v in stats.items() if k.startswith("refused_") and v},
        "fuzz_endpoint_delivered": stats.get("delivered"),
    }
