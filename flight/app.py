"""The flight application: authenticate what comes up, dispatch it, send reports down.

:meth:`FlightApp.poll` never blocks: it takes the bundles the delivery endpoint has put in
its inbox, and for each one, in one database transaction, checks size, decoding and
authentication (anything that fails is answered with a :class:`Rejection` and never reaches
a handler), records the used sequence number, acknowledges, and runs the handler. A later
autonomy loop calls ``poll()`` once per tick on its own thread. Handlers run inside that
transaction, with the delivery endpoint waiting: they must be quick (start work, don't do it).

Downlink streams are priority classes (order holds within one): 2 control (acks,
rejections), 1 reports and events, 0 bulk (snapshots, images).

Rejections cost downlink, so they are rate-limited per source (key and sender; undecodable input
is one source): a token bucket of :data:`REJECTIONS_BURST`, refilled at
:data:`REJECTIONS_PER_S` per mission second. One beyond it is not sent, only counted
(``rejections_suppressed``); their log lines are rate-limited too.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

from flight.dispatcher import Dispatcher, Rejected
from shared.auth import AuthError, Key, Verifier
from shared.clock import Clock
from shared.codec import DecodeError
from shared.delivery import PRIORITY_CONTROL, PRIORITY_REPORT, Delivery, Endpoint
from shared.ratelimit import LimitedLog, TokenBuckets
from shared.protocol import (
    MAX_COMMAND_BYTES, Ack, Command, Event, Message, OperatorAction, Rejection, Signed, decode, encode,
)

__all__ = ["FlightApp"]

log = logging.getLogger("flight")

REJECTIONS_BURST = 20
REJECTIONS_PER_S = 0.5
_WINDOWS_KEY = "auth.windows"


class FlightApp:
    def __init__(self, endpoint: Endpoint, clock: Clock, keys: dict[str, Key]) -> None:
        self.endpoint = endpoint
        self.clock = clock
        self.store = endpoint.store
        self.verifier = Verifier(keys, self.store.get(_WINDOWS_KEY, {}))
        self.dispatcher = Dispatcher()
        self.on_action: Callable[[OperatorAction, "FlightApp"], None] | None = None
        self.executed = 0
        self.rejections_suppressed = 0
        self._rejections = TokenBuckets(REJECTIONS_PER_S, REJECTIONS_BURST)
        self._log = LimitedLog(log)
        self.dispatcher.register("ping", _ping)

    # ------------------------------------------------------------ the loop's two calls
    def poll(self, limit: int = 50) -> int:
        """Handle what has arrived (at most ``limit`` bundles); returns how many."""
        return self.endpoint.consume(self._handle, limit)

    def send_down(self, message: Message, priority: int = PRIORITY_REPORT) -> tuple[int, int]:
        """Queue a message for the ground (persisted; sent by the delivery endpoint)."""
        return self.endpoint.send(encode(message), stream=priority, priority=priority)

    # ------------------------------------------------------------ handling one bundle
    def _handle(self, delivery: Delivery) -> None:
        if delivery.expired:
            log.warning("uplink bundle %d/%d expired before it arrived; nothing executed",
                        delivery.stream, delivery.seq)
            return
        now = self.clock.now()
        try:
            message = decode(delivery.payload)
        except DecodeError as exc:
            self._reject(None, "malformed", str(exc), now)
            return
        if not isinstance(message, Signed):
            self._reject(None, "unsupported", f"{type(message).__name__} is not an uplink message", now)
            return
        if len(delivery.payload) > MAX_COMMAND_BYTES:
            self._reject(message, "oversized", f"{len(delivery.payload)} bytes > {MAX_COMMAND_BYTES}", now)
            return
        try:
            self.verifier.verify(message, now)
        except AuthError as exc:
            self._reject(message, exc.code, exc.detail, now)
            return
        self.store.put(_WINDOWS_KEY, self.verifier.windows)  # same transaction as the effects
        if isinstance(message, Command):
            self._run_command(message, now)
        else:
            self._run_action(message, now)

    def _run_command(self, command: Command, now: float) -> None:
        try:
            handler = self.dispatcher.resolve(command)
        except Rejected as exc:
            self._reject(command, exc.code, exc.detail, now)
            return
        if self._run(command, lambda: handler(command, self), now):
            self.executed += 1
            log.info("command %s %s(%s) accepted", command.id, command.name, command.args)

    def _run_action(self, action: OperatorAction, now: float) -> None:
        if self.on_action is None:
            self._reject(action, "unsupported", "no behaviour is running to take operator actions", now)
            return
        self._run(action, lambda: self.on_action(action, self), now)  # type: ignore[misc]

    def _run(self, message: Signed, handle: Callable[[], None], now: float) -> bool:
        """Run a handler; acknowledge it, or answer the handler's refusal (``Rejected``, raised
        before it changed anything) or its failure with one Rejection, never both."""
        try:
            handle()
        except Rejected as exc:
            self._reject(message, exc.code, exc.detail, now)
            return False
        except Exception as exc:  # a failing handler is reported, never fatal to the link
            log.exception("%s failed", message.id)
            self._reject(message, "failed", f"{type(exc).__name__}: {exc}", self.clock.now())
            return False
        self.send_down(Ack(message.id, now), PRIORITY_CONTROL)
        return True

    def _reject(self, message: Signed | None, code: str, detail: str, now: float) -> None:
        """Answer a refused message with a Rejection, unless its source used up its share."""
        command_id = message.id if message is not None else ""
        source = f"{message.key_id}/{message.sender}" if message is not None else ""
        self._log.warning(code, "rejected %s: %s (%s)", command_id or "<undecodable>", code, detail[:200])
        if not self._rejections.allow(source, now):
            self.rejections_suppressed += 1
            return
        self.send_down(Rejection(command_id, code, detail[:512], now), PRIORITY_CONTROL)


def _ping(command: Command, app: FlightApp) -> None:
    """Answer with a ``pong`` carrying the command's issue time (the ground measures the RTT)."""
    app.send_down(Event("", "pong", app.clock.now(), {"command": command.id, "issued_at": command.issued_at}))
