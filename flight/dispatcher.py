"""The flight command dispatcher: a registry of named handlers with argument checking.

Later issues register their commands here (``run_block``, ``snapshot``, ...) the same way the
built-in ``ping`` is registered. The dispatcher only sees commands that already passed
authentication (see ``flight.app``); it answers "which handler, are the arguments right".
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from shared import values
from shared.errors import FieldError
from shared.protocol import Command

if TYPE_CHECKING:
    from flight.app import FlightApp

__all__ = ["Dispatcher", "Rejected", "Handler", "ArgSpec"]

Handler = Callable[[Command, "FlightApp"], None]
ArgSpec = Mapping[str, type | tuple[type, ...]]


class Rejected(Exception):
    """A command refused before it runs; ``code`` is one of protocol.REJECTION_CODES."""

    def __init__(self, code: str, detail: str) -> None:
        super().__init__(f"{code}: {detail}")
        self.code, self.detail = code, detail


@dataclass(frozen=True)
class _Entry:
    handler: Handler
    args: ArgSpec
    required: frozenset[str]
    check: Callable[[dict[str, Any]], str | None] | None = field(default=None)


class Dispatcher:
    def __init__(self) -> None:
        self._entries: dict[str, _Entry] = {}

    def register(
        self,
        name: str,
        handler: Handler,
        *,
        args: ArgSpec | None = None,
        required: tuple[str, ...] = (),
        check: Callable[[dict[str, Any]], str | None] | None = None,
        replace: bool = False,
    ) -> None:
        """``args`` maps each accepted argument to its type(s); ``required`` must be present;
        ``check`` returns an error text for semantically bad arguments (or None); ``replace``
        lets a new version of a command (an uplinked procedure's) take the old one's place."""
        if name in self._entries and not replace:
            raise ValueError(f"command {name!r} is already registered")
        spec = dict(args or {})
        missing = set(required) - set(spec)
        if missing:
            raise ValueError(f"required arguments {sorted(missing)} are not in the spec")
        self._entries[name] = _Entry(handler, spec, frozenset(required), check)

    def names(self) -> list[str]:
        return sorted(self._entries)

    def resolve(self, command: Command) -> Handler:
        """The handler for ``command``, or :class:`Rejected` with the reason."""
        entry = self._entries.get(command.name)
        if entry is None:
            raise Rejected("unknown_command", f"no command {command.name!r}; known: {', '.join(self.names())}")
        unknown = set(command.args) - set(entry.args)
        if unknown:
            raise Rejected("bad_args", f"{command.name}: unknown arguments {sorted(unknown)}")
        missing = entry.required - set(command.args)
        if missing:
            raise Rejected("bad_args", f"{command.name}: missing arguments {sorted(missing)}")
        try:
            for key, value in command.args.items():
                values.of_type(value, key, entry.args[key])
        except FieldError as exc:
            raise Rejected("bad_args", f"{command.name}: {exc}") from None
        if entry.check:
            problem = entry.check(command.args)
            if problem:
                raise Rejected("bad_args", f"{command.name}: {problem}")
        return entry.handler
