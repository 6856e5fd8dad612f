"""Bundles: the delay-tolerant framing around every message on the link.

Three kinds share one head byte ``version << 4 | kind``:

* data ``[head, source, stream, seq, created, lifetime, priority, tx, copy, copies, payload]``
  -- one application message. ``(source, stream, seq)`` is its id; ``tx`` numbers the
  transmission round (1, 2, ...) and ``copy``/``copies`` the redundant copies of one round,
  so the receiver can tell a retransmission from a duplicate and count lost copies.
* skip -- same layout, empty payload: the sender gave up on ``seq`` (its lifetime ended) and
  tells the receiver not to wait for it.
* ack ``[head, source, ack_no, copy, copies, loss_permille, [[stream, cum, [[lo, hi], ...]], ...]]``
  -- cumulative (every seq <= cum consumed) plus selective ranges, and the acker's measured loss
  of the copies it received, which sizes the sender's redundancy.

A lifetime is whole seconds (varint-small on the wire); times are float64 mission seconds.
Every integer is range-checked when decoded: sequence numbers, cumulative acks and ranges fit
SQLite's INTEGER (at most 2**63 - 1), times are finite, so nothing from the wire can fail later
where it is stored or computed with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from shared.codec import DecodeError, Limits, pack, unpack

__all__ = [
    "BUNDLE_VERSION",
    "DataBundle",
    "AckBundle",
    "StreamAck",
    "encode_bundle",
    "decode_bundle",
    "MAX_BUNDLE_BYTES",
    "MAX_RANGES",
    "MAX_SEQ",
]

BUNDLE_VERSION = 1
KIND_DATA, KIND_SKIP, KIND_ACK = 0, 1, 2
MAX_BUNDLE_BYTES = 200 * 1024
MAX_RANGES = 64
MAX_COPIES = 16
_LIMITS = Limits(max_bytes=MAX_BUNDLE_BYTES, max_bin=MAX_BUNDLE_BYTES, max_str=64, max_array=256, max_map=0, max_depth=6)
MAX_SEQ = 2**63 - 1  # SQLite's largest INTEGER: sequence numbers are stored
MAX_TIME_S = 1e12  # mission seconds (~31,700 years)


@dataclass(frozen=True)
class DataBundle:
    source: str
    stream: int
    seq: int
    created: float
    lifetime: int
    priority: int
    payload: bytes
    tx: int = 1
    copy: int = 0
    copies: int = 1
    skip: bool = False

    @property
    def id(self) -> str:
        return f"{self.source}/{self.stream}/{self.seq}"

    @property
    def expires(self) -> float:
        return self.created + self.lifetime


@dataclass(frozen=True)
class StreamAck:
    stream: int
    cum: int
    ranges: tuple[tuple[int, int], ...] = ()

    def covers(self, seq: int) -> bool:
        return seq <= self.cum or any(lo <= seq <= hi for lo, hi in self.ranges)


@dataclass(frozen=True)
class AckBundle:
    source: str
    ack_no: int
    loss_permille: int
    streams: tuple[StreamAck, ...]
    copy: int = 0
    copies: int = 1


def encode_bundle(bundle: DataBundle | AckBundle) -> bytes:
    if isinstance(bundle, AckBundle):
        streams = [[s.stream, s.cum, [list(r) for r in s.ranges]] for s in bundle.streams]
        return pack([BUNDLE_VERSION << 4 | KIND_ACK, bundle.source, bundle.ack_no, bundle.copy,
                     bundle.copies, bundle.loss_permille, streams])
    kind = KIND_SKIP if bundle.skip else KIND_DATA
    return pack([BUNDLE_VERSION << 4 | kind, bundle.source, bundle.stream, bundle.seq, float(bundle.created),
                 int(bundle.lifetime), bundle.priority, bundle.tx, bundle.copy, bundle.copies, bundle.payload])


def _int(v: Any, where: str, lo: int = 0, hi: int = MAX_SEQ) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise DecodeError(f"bundle {where}: expected an integer in [{lo}, {hi}], got {v!r}")
    return v


def _source(v: Any) -> str:
    if not isinstance(v, str) or not 0 < len(v) <= 32:
        raise DecodeError(f"bundle source: expected a name, got {v!r}")
    return v


def decode_bundle(raw: bytes) -> DataBundle | AckBundle:
    """Parse one bundle from the link, or raise :class:`DecodeError`."""
    v = unpack(raw, _LIMITS)
    if not isinstance(v, list) or not v:
        raise DecodeError("bundle: expected an array")
    head = _int(v[0], "head", 0, 255)
    if head >> 4 != BUNDLE_VERSION:
        raise DecodeError(f"bundle: unsupported version {head >> 4}")
    kind = head & 0xF
    if kind == KIND_ACK:
        return _decode_ack(v)
    if kind not in (KIND_DATA, KIND_SKIP):
        raise DecodeError(f"bundle: unknown kind {kind}")
    if len(v) != 11:
        raise DecodeError(f"bundle: a data bundle has 11 fields, got {len(v)}")
    created = v[4]
    if isinstance(created, bool) or not isinstance(created, (int, float)) or not (
            math.isfinite(created) and abs(created) <= MAX_TIME_S):
        raise DecodeError(f"bundle created: expected a finite time of at most {MAX_TIME_S:g} s, got {created!r}")
    payload = v[10]
    if not isinstance(payload, bytes):
        raise DecodeError("bundle payload: expected bytes")
    copies = _int(v[9], "copies", 1, MAX_COPIES)
    return DataBundle(
        source=_source(v[1]), stream=_int(v[2], "stream", 0, 255), seq=_int(v[3], "seq", 1),
        created=float(created), lifetime=_int(v[5], "lifetime", 0, 2**32), priority=_int(v[6], "priority", 0, 7),
        payload=payload, tx=_int(v[7], "tx", 1, 2**32), copy=_int(v[8], "copy", 0, copies - 1), copies=copies,
        skip=kind == KIND_SKIP,
    )


def _decode_ack(v: list[Any]) -> AckBundle:
    if len(v) != 7:
        raise DecodeError(f"bundle: an ack has 7 fields, got {len(v)}")
    copies = _int(v[4], "copies", 1, MAX_COPIES)
    if not isinstance(v[6], list) or len(v[6]) > 256:
        raise DecodeError("ack streams: expected a list of at most 256")
    streams = []
    for i, s in enumerate(v[6]):
        if not isinstance(s, list) or len(s) != 3 or not isinstance(s[2], list) or len(s[2]) > MAX_RANGES:
            raise DecodeError(f"ack streams[{i}]: expected [stream, cum, ranges]")
        ranges = []
        for r in s[2]:
            if not isinstance(r, list) or len(r) != 2:
                raise DecodeError(f"ack streams[{i}]: a range is [lo, hi]")
            lo, hi = _int(r[0], "range lo"), _int(r[1], "range hi")
            if hi < lo:
                raise DecodeError(f"ack streams[{i}]: empty range [{lo}, {hi}]")
            ranges.append((lo, hi))
        streams.append(StreamAck(_int(s[0], "stream", 0, 255), _int(s[1], "cum"), tuple(ranges)))
    return AckBundle(
        source=_source(v[1]), ack_no=_int(v[2], "ack_no"), loss_permille=_int(v[5], "loss", 0, 1000),
        streams=tuple(streams), copy=_int(v[3], "copy", 0, copies - 1), copies=copies,
    )
