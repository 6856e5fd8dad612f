"""Token buckets: how the link keeps what refused input costs bounded (the rejections it sends
back, the log lines it writes), whatever the rate of that input."""

from __future__ import annotations

import logging
import time
from collections import OrderedDict
from collections.abc import Hashable

__all__ = ["TokenBuckets", "LimitedLog"]


class TokenBuckets:
    """One bucket per key: ``burst`` tokens at most, refilled at ``rate`` per second of the
    caller's clock. Only the ``max_keys`` most recently used keys are remembered, so many
    distinct keys cannot grow it (a forgotten key starts again with a full bucket)."""

    def __init__(self, rate: float, burst: float, max_keys: int = 256) -> None:
        self.rate, self.burst, self.max_keys = rate, burst, max_keys
        self._buckets: OrderedDict[Hashable, tuple[float, float]] = OrderedDict()  # key -> (tokens, t)

    def allow(self, key: Hashable, now: float) -> bool:
        """Take one token of ``key``'s bucket if there is one."""
        tokens, t = self._buckets.pop(key, (self.burst, now))
        tokens = min(self.burst, tokens + max(0.0, now - t) * self.rate)
        allowed = tokens >= 1.0
        self._buckets[key] = (tokens - 1.0 if allowed else tokens, now)
        while len(self._buckets) > self.max_keys:
            self._buckets.popitem(last=False)
        return allowed


class LimitedLog:
    """Warnings about refused input, at most ``burst`` lines per reason and then ``rate`` per
    wall second; the next line written says how many were held back."""

    def __init__(self, logger: logging.Logger, rate: float = 0.2, burst: int = 10) -> None:
        self.logger = logger
        self._buckets = TokenBuckets(rate, burst)
        self._held: dict[str, int] = {}

    def warning(self, reason: str, msg: str, *args: object) -> None:
        if not self._buckets.allow(reason, time.monotonic()):
            self._held[reason] = self._held.get(reason, 0) + 1
            return
        held = self._held.pop(reason, 0)
        if held:
            msg += f" ({held} more like it not logged)"
        self.logger.warning(msg, *args)
