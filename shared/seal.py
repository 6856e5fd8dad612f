"""Authenticated encryption of every bundle on the link, both ways, after CCSDS SDLS.

A sealed bundle is a security header and the AEAD (ChaCha20-Poly1305) of the whole bundle
(data, skip or ack: source, stream, sequence, ack fields, payload, all of it):

    version 0xA1 (1 B) | key id length n (1 B) | key id (n B, ASCII, 1-32) | epoch (4 B) | counter (8 B)
    | ciphertext | tag (16 B)                                    (integers big-endian)

The header is the associated data, so every field of it is bound to the ciphertext. The key of
a direction is HKDF-SHA256 of the key file's secret with the key id, the epoch and the direction
(``up``: ground to flight, ``down``: flight to ground), so a bundle sent one way does not open the
other way, nor under another epoch. The nonce is the counter (four zero bytes, then the counter):
each side's counters are persisted ahead of use (:mod:`shared.seal_state`) and never repeat
under one key and epoch, and the receiver's replay window over them refuses anything it let in
before, in this run or any earlier one. The link emulator, which has no key, forwards sealed
bytes it cannot read.

Opening checks, cheapest first: size, header, key id, epoch, the replay window, then the tag;
only an authentic bundle moves the window. What fails raises :class:`SealRefused` with one of
:data:`SEAL_REFUSALS`, counted here.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

from cryptography.exceptions import InvalidTag
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.ciphers.aead import ChaCha20Poly1305
from cryptography.hazmat.primitives.kdf.hkdf import HKDF

from shared.auth import Key, load_keys
from shared.bundle import MAX_BUNDLE_BYTES
from shared.seal_state import SIDES, SealSetupError, SealState

__all__ = ["LinkSeal", "SealRefused", "SealSetupError", "SEAL_REFUSALS", "MAX_SEAL_OVERHEAD", "link_key"]

VERSION = 0xA1
TAG_BYTES = 16
MAX_KEY_ID = 32
MAX_SEAL_OVERHEAD = 2 + MAX_KEY_ID + 4 + 8 + TAG_BYTES  # 62 B
SEAL_REFUSALS = (
    "not_sealed",  # too short, or not a sealed bundle of this version
    "oversized",  # longer than the largest bundle sealed
    "unknown_key",  # another key id than the link's
    "wrong_epoch",  # another epoch of the link's key (an old one after a rotation, or a newer one)
    "replayed",  # a counter already received (a replay, or a copy the link duplicated)
    "too_old",  # a counter below the replay window
    "forged",  # the tag does not verify: forged, tampered with, or sealed with another key
)
_SALT = b"r2-link-v1"
_DIRECTIONS = {"g": ("up", "down"), "f": ("down", "up")}  # side -> (direction it seals, direction it opens)


class SealRefused(Exception):
    """Bytes from the link that are not an authentic, fresh bundle of this link."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


def link_key(directory: str | Path, key_id: str | None = None) -> Key:
    """The key the link is sealed with: ``key_id``, or the first key of the folder by id (the
    same rule on both sides, and the one ``ground send`` signs with by default)."""
    directory = Path(directory)
    try:
        keys = load_keys(directory) if directory.is_dir() else {}
    except ValueError as exc:
        raise SealSetupError(str(exc)) from exc
    if not keys:
        raise SealSetupError(f"no key in {directory}: the link cannot be sealed (run `ground keys generate`)")
    if key_id is None:
        return keys[sorted(keys)[0]]
    if key_id not in keys:
        raise SealSetupError(f"no key {key_id!r} in {directory}; have {sorted(keys)}")
    return keys[key_id]


def _direction_key(key: Key, direction: str) -> ChaCha20Poly1305:
    info = b"r2 link|" + key.key_id.encode() + b"|" + struct.pack(">I", key.epoch) + b"|" + direction.encode()
    return ChaCha20Poly1305(HKDF(algorithm=hashes.SHA256(), length=32, salt=_SALT, info=info).derive(key.secret))


class LinkSeal:
    """One side's seal: seals what it sends, opens what it receives, under one key and epoch."""

    def __init__(self, key: Key, state: SealState) -> None:
        kid = key.key_id.encode("ascii", errors="replace")
        if not 1 <= len(kid) <= MAX_KEY_ID or not key.key_id.isascii():
            raise SealSetupError(f"key id {key.key_id!r}: a link key id is 1-{MAX_KEY_ID} ASCII characters")
        self.key_id, self.epoch, self.side = key.key_id, key.epoch, state.side
        self.state = state
        out, into = _DIRECTIONS[state.side]
        self._seal_with, self._open_with = _direction_key(key, out), _direction_key(key, into)
        self._prefix = struct.pack(">BB", VERSION, len(kid)) + kid
        self._epoch_bytes = struct.pack(">I", key.epoch)
        self._header_len = len(self._prefix) + 4 + 8
        self.overhead = self._header_len + TAG_BYTES
        self.sealed = self.opened = 0
        self.refused = dict.fromkeys(SEAL_REFUSALS, 0)
        self._dirty = False

    @classmethod
    def load(cls, directory: str | Path, side: str, key_id: str | None = None) -> "LinkSeal":
        """The seal of ``side`` (``g`` or ``f``) from a key folder; SealSetupError says why not."""
        if side not in SIDES:
            raise ValueError(f"side must be one of {sorted(SIDES)}, not {side!r}")
        key = link_key(directory, key_id)
        state = SealState.open(directory, key, side)
        try:
            return cls(key, state)
        except BaseException:
            state.close()
            raise

    def seal(self, plain: bytes) -> bytes:
        """The sealed form of one bundle, under a counter never used before."""
        header = self._prefix + self._epoch_bytes + struct.pack(">Q", self.state.next_counter())
        self.sealed += 1
        return header + self._seal_with.encrypt(_nonce(header[-8:]), plain, header)

    def unseal(self, raw: bytes) -> bytes:
        """The bundle inside ``raw``, or :class:`SealRefused` (counted) if it is not an
        authentic, fresh one of this link."""
        try:
            plain = self._unseal(raw)
        except SealRefused as exc:
            self.refused[exc.reason] += 1
            raise
        self.opened += 1
        return plain

    def _unseal(self, raw: bytes) -> bytes:
        if len(raw) > MAX_BUNDLE_BYTES + MAX_SEAL_OVERHEAD:
            raise SealRefused("oversized", f"{len(raw)} bytes")
        if len(raw) < 2 or raw[0] != VERSION:
            raise SealRefused("not_sealed", f"{len(raw)} bytes without the seal's header")
        n = raw[1]
        if len(raw) < 2 + n + 12 + TAG_BYTES:
            raise SealRefused("not_sealed", f"{len(raw)} bytes: shorter than a sealed bundle")
        if raw[:2 + n] != self._prefix:
            raise SealRefused("unknown_key", f"key id {raw[2:2 + n]!r} is not the link's ({self.key_id!r})")
        header = raw[:self._header_len]
        epoch, counter = struct.unpack(">IQ", header[-12:])
        if epoch != self.epoch:
            raise SealRefused("wrong_epoch", f"epoch {epoch}, the link is at epoch {self.epoch}")
        if counter == 0:
            raise SealRefused("not_sealed", "counter 0 is never sealed")
        window = self.state.window
        why = window.check(counter)
        if why:
            raise SealRefused("too_old" if window.top - counter >= window.size else "replayed", why)
        try:
            plain = self._open_with.decrypt(_nonce(header[-8:]), raw[self._header_len:], header)
        except InvalidTag:
            raise SealRefused("forged", f"{len(raw)} bytes whose tag does not verify") from None
        self.state.window.accept(counter)
        self._dirty = True
        return plain

    def persist(self) -> None:
        """Put the replay window on disk if it moved (before what it let in is committed)."""
        if self._dirty:
            self.state.save()
            self._dirty = False

    def stats(self) -> dict[str, Any]:
        return {"link_key": self.key_id, "link_epoch": self.epoch, "sealed": self.sealed, "opened": self.opened,
                **{f"refused_{reason}": n for reason, n in self.refused.items()}}

    def close(self) -> None:
        self.state.close()


def _nonce(counter: bytes) -> bytes:
    return b"\x00\x00\x00\x00" + counter
