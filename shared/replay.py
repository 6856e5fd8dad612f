"""The anti-replay window of CCSDS SDLS: the highest sequence number accepted and a bitmap of
the ``size`` numbers below it. A number above the top is fresh; one inside the window is fresh
unless its bit is set; one below the window is refused (it cannot be told from a replay).

Both the command signatures (:mod:`shared.auth`, 64 numbers) and the link seal
(:mod:`shared.seal`, thousands: every copy of every bundle takes a number) keep one."""

from __future__ import annotations

__all__ = ["ReplayWindow", "WINDOW"]

WINDOW = 64


class ReplayWindow:
    """Highest sequence number seen and a bitmap of the ``size`` below it (bit i: top - i)."""

    def __init__(self, top: int = -1, bits: int = 0, size: int = WINDOW) -> None:
        self.top, self.bits, self.size = top, bits, size

    def check(self, seq: int) -> str | None:
        """None if ``seq`` is fresh, else why not."""
        if seq > self.top:
            return None
        offset = self.top - seq
        if offset >= self.size:
            return f"sequence {seq} is older than the window (highest {self.top})"
        if self.bits >> offset & 1:
            return f"sequence {seq} already used"
        return None

    def accept(self, seq: int) -> None:
        if seq > self.top:
            shift = seq - self.top
            self.bits = ((self.bits << shift) | 1) & ((1 << self.size) - 1) if shift < self.size else 1
            self.top = seq
        else:
            self.bits |= 1 << (self.top - seq)

    def to_state(self) -> list[int]:
        return [self.top, self.bits]

    @classmethod
    def from_state(cls, state: list[int] | None, size: int = WINDOW) -> "ReplayWindow":
        return cls(state[0], state[1], size) if state else cls(size=size)
