"""Command authentication as CCSDS SDLS does it: a MAC, a key id, a sequence number.

* The MAC is HMAC-SHA256 over a domain tag and the message's canonical bytes with an empty
  MAC field (``shared.protocol.encode`` sorts maps, so signer and verifier agree byte for byte).
* Each sender numbers its messages with a monotonic sequence; the receiver keeps, per key and
  sender, the highest number seen and a bitmap of the ``WINDOW`` numbers below it, so a replay
  (or a number that fell out of the window) is refused while out-of-order arrival within the
  window is accepted.
* Keys live in files (``ground keys generate``), one JSON object per key:
  ``{"key_id": ..., "secret": hex, "epoch": N}``. Files are secrets: created 0600 and
  git-ignored. The epoch is the link's (:mod:`shared.seal`): a new key starts at epoch 1 with a
  fresh link state for both sides beside it, and :func:`rotate_key` sets up the next epoch.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import json
import secrets
from dataclasses import dataclass
from pathlib import Path

from shared import seal_state
from shared.atomic import write_atomic
from shared.protocol import Signed, encode
from shared.replay import WINDOW, ReplayWindow

__all__ = [
    "AuthError",
    "Key",
    "generate_key",
    "load_key",
    "load_keys",
    "rotate_key",
    "sign",
    "ReplayWindow",
    "Verifier",
    "DEFAULT_KEYS_DIR",
    "WINDOW",
]

DEFAULT_KEYS_DIR = Path(__file__).resolve().parents[1] / "ops" / "keys"
MAX_CLOCK_AHEAD_S = 30.0  # a command "issued" further in the board's future is refused
_DOMAIN = b"r2-uplink-v1\x00"


class AuthError(Exception):
    """A message that must not be executed; ``code`` is one of protocol.REJECTION_CODES."""

    def __init__(self, code: str, detail: str) -> None:
        super().__init__(f"{code}: {detail}")
        self.code = code
        self.detail = detail


@dataclass(frozen=True)
class Key:
    key_id: str
    secret: bytes
    epoch: int = 0  # the link's key epoch (shared.seal); 0: none set up yet

    def __repr__(self) -> str:  # never print the secret
        return f"Key({self.key_id!r}, epoch {self.epoch})"


def _key_bytes(key: Key) -> bytes:
    return (json.dumps({"key_id": key.key_id, "secret": key.secret.hex(), "epoch": key.epoch}) + "\n").encode()


def generate_key(directory: str | Path = DEFAULT_KEYS_DIR, key_id: str | None = None) -> tuple[Key, Path]:
    """Create a new 256-bit key file ``<dir>/<key_id>.key`` (mode 0600) at epoch 1, with a
    fresh link state for the ground and the flight beside it.

    The key is written whole to a hidden temporary file and then linked into place, which fails
    if the name exists: a process reading the folder at the same time (trials of a sweep start
    together) never sees a half-written key, and an existing key is never replaced."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    key = Key(key_id or f"k{secrets.token_hex(3)}", secrets.token_bytes(32), epoch=1)
    path = directory / f"{key.key_id}.key"
    try:
        write_atomic(path, _key_bytes(key), durable=True, exclusive=True)
    except FileExistsError:
        raise FileExistsError(f"{path} exists; choose another key id") from None
    with seal_state.locked(directory, key.key_id):
        for side in seal_state.SIDES:
            seal_state.write_fresh(directory, key, side)
    return key, path


def rotate_key(directory: str | Path, key_id: str) -> Key:
    """Set up the next epoch of a key: the key file's epoch goes up by one and both sides'
    link states in this folder start it fresh (new link keys, counters from 1). Refused while
    a ground or flight process holds the key. Copy the key file to the flight's key folder
    (and its ``<id>.f.state`` if the flight's was lost)."""
    directory = Path(directory)
    path = directory / f"{key_id}.key"
    load_key(path)  # a missing or broken key file is refused before anything is made beside it
    with seal_state.locked(directory, key_id):
        key = load_key(path)
        if key.epoch >= seal_state.MAX_EPOCH:
            raise ValueError(f"{path}: epoch: {key.epoch} is the last one; generate a new key")
        key = dataclasses.replace(key, epoch=key.epoch + 1)
        write_atomic(path, _key_bytes(key), durable=True)  # first: a state older than its key starts fresh
        for side in seal_state.SIDES:
            seal_state.write_fresh(directory, key, side)
    return key


def load_key(path: str | Path) -> Key:
    """Read one key file; a broken file raises ValueError naming it."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        key = Key(str(data["key_id"]), bytes.fromhex(data["secret"]), data.get("epoch", 0))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a key file ({exc})") from exc
    if len(key.secret) < 16:
        raise ValueError(f"{path}: secret shorter than 128 bits")
    if isinstance(key.epoch, bool) or not isinstance(key.epoch, int) or not 0 <= key.epoch <= seal_state.MAX_EPOCH:
        raise ValueError(f"{path}: epoch: expected an integer in [0, {seal_state.MAX_EPOCH}], got {key.epoch!r}")
    return key


def load_keys(directory: str | Path = DEFAULT_KEYS_DIR) -> dict[str, Key]:
    """Every ``*.key`` file of a folder, by key id."""
    keys = {}
    for path in sorted(Path(directory).glob("*.key")):
        key = load_key(path)
        keys[key.key_id] = key
    return keys


def _mac(key: Key, message: Signed) -> bytes:
    return hmac.new(key.secret, _DOMAIN + encode(message.unsigned()), hashlib.sha256).digest()  # type: ignore[arg-type]


def sign(message: Signed, key: Key) -> Signed:
    """The message with its key id set and its MAC filled in."""
    with_key = dataclasses.replace(message, key_id=key.key_id, mac=b"")  # type: ignore[type-var]
    return dataclasses.replace(with_key, mac=_mac(key, with_key))


class Verifier:
    """Checks signed uplink messages against known keys, a clock time and replay windows.

    ``windows`` is the persistent map ``"key/sender" -> [top, bits]``; the caller stores it in
    the same transaction as the command's effects, so a restart neither forgets a used number
    nor burns an unused one.
    """

    def __init__(self, keys: dict[str, Key], windows: dict[str, list[int]] | None = None) -> None:
        self.keys = keys
        self.windows = dict(windows or {})

    def verify(self, message: Signed, now: float) -> None:
        """Raise :class:`AuthError` unless the message is authentic, fresh and in time;
        on success the sequence number is marked used."""
        if not message.mac:
            raise AuthError("unsigned", "the message carries no MAC")
        key = self.keys.get(message.key_id)
        if key is None:
            raise AuthError("unknown_key", f"key id {message.key_id!r} is not known on board")
        if not hmac.compare_digest(_mac(key, message), message.mac):
            raise AuthError("bad_mac", "the MAC does not verify (forged or corrupted)")
        if now > message.issued_at + message.lifetime:
            late = now - message.issued_at - message.lifetime
            raise AuthError("expired", f"lifetime {message.lifetime:g} s ended {late:.3f} s ago")
        if message.issued_at > now + MAX_CLOCK_AHEAD_S:
            raise AuthError("future", f"issued {message.issued_at - now:.1f} s ahead of the board clock")
        slot = f"{message.key_id}/{message.sender}"
        window = ReplayWindow.from_state(self.windows.get(slot))
        why = window.check(message.seq)
        if why:
            raise AuthError("replay", why)
        window.accept(message.seq)
        self.windows[slot] = window.to_state()
