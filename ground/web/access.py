"""Who may use the station in a browser: a login token made by ``ground keys web-token``, a
session cookie that expires, a CSRF token on every action (actions are POSTs), and no
listening beyond loopback without TLS.

The token is the operator's secret like the signing key beside it: whoever holds the page's
session can send signed actions, so the session is HttpOnly, SameSite=Strict and short-lived,
and every POST must carry the session's CSRF token and, when the browser says where it comes
from, this station's own origin."""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from shared.atomic import write_atomic

__all__ = ["AccessError", "TOKEN_FILE", "make_token", "read_token", "Sessions", "Session", "check_bind"]

TOKEN_FILE = "web.token"
_TOKEN_BYTES = 24


class AccessError(Exception):
    """A refusal to serve or to log in; the message says what to do."""


def make_token(keys_dir: Path, *, replace: bool = False) -> Path:
    """Write a new login token ``<keys_dir>/web.token`` (0600); refused if one exists unless
    ``replace`` (which logs every browser out at the station's next start)."""
    keys_dir.mkdir(parents=True, exist_ok=True)
    path = keys_dir / TOKEN_FILE
    try:
        write_atomic(path, (secrets.token_urlsafe(_TOKEN_BYTES) + "\n").encode(), durable=True, exclusive=not replace)
    except FileExistsError:
        raise AccessError(f"{path} exists (use --force to make a new one)") from None
    return path


def read_token(keys_dir: Path) -> str:
    path = keys_dir / TOKEN_FILE
    try:
        token = path.read_text().strip()
    except FileNotFoundError:
        raise AccessError(f"no login token {path}: run `ground keys web-token`") from None
    except OSError as exc:
        raise AccessError(f"cannot read the login token {path}: {exc.strerror or exc}") from None
    if len(token) < 16:
        raise AccessError(f"{path}: the login token is too short (make a new one: `ground keys web-token --force`)")
    if path.stat().st_mode & 0o077:
        raise AccessError(f"{path}: readable by others (chmod 600 {path})")
    return token


@dataclass(frozen=True)
class Session:
    id: str
    csrf: str
    expires: float  # on the sessions' clock (time.monotonic by default)


class Sessions:
    """Logged-in browsers: a random session id per login, each with its CSRF token and expiry."""

    def __init__(self, token: str, lifetime_s: float, *, clock: Callable[[], float] = time.monotonic) -> None:
        self._token = token
        self.lifetime_s = lifetime_s
        self._clock = clock
        self._lock = threading.Lock()
        self._sessions: dict[str, Session] = {}

    def login(self, token: str) -> Session:
        if not hmac.compare_digest(token.strip().encode(), self._token.encode()):
            raise AccessError("wrong login token (it is in the station's keys folder, web.token)")
        s = Session(secrets.token_urlsafe(24), secrets.token_urlsafe(24), self._clock() + self.lifetime_s)
        with self._lock:
            now = self._clock()
            self._sessions = {k: v for k, v in self._sessions.items() if v.expires > now}
            self._sessions[s.id] = s
        return s

    def get(self, session_id: str | None) -> Session:
        """The live session, or AccessError saying why not (none, or expired)."""
        with self._lock:
            s = self._sessions.get(session_id or "")
            if s is None:
                raise AccessError("not logged in")
            if s.expires <= self._clock():
                del self._sessions[s.id]
                raise AccessError("the login has expired: log in again")
            return s

    def check_csrf(self, session: Session, sent: str | None) -> None:
        if not sent or not hmac.compare_digest(sent.encode(), session.csrf.encode()):
            raise AccessError("the action carries no valid CSRF token: reload the page")

    def file_key(self, session: Session) -> str:
        """The key in the URLs of files a browser fetches without its cookie (rerun's web viewer
        fetches .rrd files with credentials omitted): derived from the session, dies with it."""
        return hmac.new(session.csrf.encode(), b"files", "sha256").hexdigest()[:32]

    def by_file_key(self, key: str) -> Session:
        """The live session whose :meth:`file_key` is ``key``, or AccessError."""
        with self._lock:
            live = [s for s in self._sessions.values() if s.expires > self._clock()]
        for s in live:
            if hmac.compare_digest(key.encode(), self.file_key(s).encode()):
                return s
        raise AccessError("the link to this file has expired with its login: reload the run's page")

    def logout(self, session_id: str | None) -> None:
        with self._lock:
            self._sessions.pop(session_id or "", None)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_bind(host: str, cert: Path | None, key: Path | None) -> None:
    """Loopback is always allowed; any other address only with a TLS certificate and key."""
    if (cert is None) != (key is None):
        raise AccessError("give both --tls-cert and --tls-key, or neither")
    for p in (cert, key):
        if p is not None and not p.is_file():
            raise AccessError(f"no TLS file {p}")
    if not is_loopback(host) and cert is None:
        raise AccessError(f"refusing to listen on {host} without TLS: pass --tls-cert and --tls-key "
                          "(or listen on 127.0.0.1 and reach it through an SSH tunnel)")
