"""msgpack with strict limits for untrusted input.

Everything that crosses the link is decoded here. Whatever the bytes, :func:`unpack` either
returns plain Python values (None, bool, int, float, str, bytes, list, dict with str keys)
or raises :class:`DecodeError` with a message saying what was wrong: never anything else, so
a receiver needs exactly one ``except`` to reject bad input and keep going.
"""

from __future__ import annotations

import math
from typing import Any

import msgpack

__all__ = ["DecodeError", "Limits", "DEFAULT_LIMITS", "pack", "unpack"]


class DecodeError(ValueError):
    """Input that is not a valid message; the text says why."""


class Limits:
    """Upper bounds applied while decoding (the decoder never allocates beyond them)."""

    def __init__(
        self,
        *,
        max_bytes: int = 256 * 1024,
        max_str: int = 4096,
        max_bin: int = 192 * 1024,
        max_array: int = 1024,
        max_map: int = 256,
        max_depth: int = 8,
    ) -> None:
        self.max_bytes = max_bytes
        self.max_str = max_str
        self.max_bin = max_bin
        self.max_array = max_array
        self.max_map = max_map
        self.max_depth = max_depth


DEFAULT_LIMITS = Limits()
_SCALARS = (type(None), bool, int, str, bytes)


def pack(value: Any) -> bytes:
    """Encode plain values (bytes stay bin, str stays str)."""
    try:
        return msgpack.packb(value, use_bin_type=True)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"cannot encode {type(value).__name__}: {exc}") from exc


def unpack(data: bytes, limits: Limits = DEFAULT_LIMITS) -> Any:
    """Decode one msgpack value from untrusted bytes, or raise :class:`DecodeError`."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise DecodeError(f"expected bytes, got {type(data).__name__}")
    if len(data) > limits.max_bytes:
        raise DecodeError(f"message of {len(data)} bytes exceeds the limit of {limits.max_bytes}")
    if len(data) == 0:
        raise DecodeError("empty message")
    try:
        value = msgpack.unpackb(
            bytes(data),
            raw=False,
            strict_map_key=True,
            use_list=True,
            max_str_len=limits.max_str,
            max_bin_len=limits.max_bin,
            max_array_len=limits.max_array,
            max_map_len=limits.max_map,
            max_ext_len=0,
        )
    except (ValueError, TypeError, OverflowError, RecursionError, msgpack.UnpackException) as exc:
        raise DecodeError(f"not valid msgpack within limits: {type(exc).__name__}: {exc}") from None
    _check_tree(value, limits.max_depth)
    return value


def _check_tree(value: Any, max_depth: int) -> None:
    """Depth limit and allowed types, iteratively (no recursion on attacker data)."""
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if depth > max_depth:
            raise DecodeError(f"nesting deeper than {max_depth}")
        if isinstance(item, float):
            if not math.isfinite(item):
                raise DecodeError("non-finite float")
        elif isinstance(item, list):
            stack.extend((x, depth + 1) for x in item)
        elif isinstance(item, dict):
            if not all(isinstance(k, str) for k in item):
                raise DecodeError("map keys must be strings")
            stack.extend((x, depth + 1) for x in item.values())
        elif not isinstance(item, _SCALARS):
            raise DecodeError(f"unsupported type {type(item).__name__}")
