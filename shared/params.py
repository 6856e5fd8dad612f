"""Declared parameters: a name, a type, a default, a range or choices, and their check.

One home for what a Task's, a Block's or a fault's parameter accepts: the flight's loader checks
a Block file with it before anything runs, the ground checks a procedure with the same rules
against the library manifest the flight sent down (:mod:`shared.procedure`), so a value the
ground lets through is one the flight accepts; the fault catalogue declares its parameters with
it. The check itself and its wording are :mod:`shared.values`'.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from shared import values

__all__ = ["PARAM_TYPES", "Param", "type_name"]

PARAM_TYPES: dict[str, type] = {"int": int, "float": float, "str": str, "bool": bool, "list": list, "dict": dict,
                                "any": object}


def type_name(t: type) -> str:
    """The declared name of a parameter type (``object`` is ``any``)."""
    return next(name for name, known in PARAM_TYPES.items() if known is t)


@dataclass(frozen=True)
class Param:
    """A declared parameter: the loader checks name, type and range before anything runs.

    ``length``: a list of that many numbers, each within ``range``; ``open_low``: the range's
    low end itself is refused; ``nonempty``: a str that may not be blank; ``choices`` may be a
    function, read when a value is checked (a list that is costly to read, or read late)."""

    name: str
    type: type = float
    default: Any = None
    range: tuple[float, float] | None = None
    choices: tuple[Any, ...] | Callable[[], tuple[Any, ...]] | None = None
    doc: str = ""
    required: bool = False
    open_low: bool = False
    length: int | None = None
    nonempty: bool = False

    def allowed(self) -> tuple[Any, ...] | None:
        """The choices (read now, if they are a function), or None: any value of the type."""
        return self.choices() if callable(self.choices) else self.choices

    def check(self, value: Any, where: str | None = None) -> Any:
        """The value converted to the declared type, or :class:`~shared.errors.FieldError` (a
        ValueError) naming ``where`` (default: the parameter) and the rule it breaks."""
        where = where or f"parameter {self.name!r}"
        low, high = self.range or (float("-inf"), float("inf"))
        if self.length is not None:
            return values.numbers(value, where, self.length, low=low, high=high, open_low=self.open_low)
        if self.type is float or (self.range is not None and self.type is object):
            value = values.number(value, where, low=low, high=high, open_low=self.open_low)
        elif self.type is int:
            value = values.integer(value, where, low=low, high=high)
        elif self.type is str:
            value = values.text(value, where, empty=not self.nonempty)
        else:
            value = values.of_type(value, where, self.type)
        allowed = self.allowed()
        if allowed is not None:
            values.choice(value, where, allowed)
        return value

    @staticmethod
    def type_from_name(name: str) -> type:
        """The type a declaration names (``float``, ``any``, ...)."""
        return PARAM_TYPES[values.choice(name, "type", PARAM_TYPES)]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the library manifest (only what is set)."""
        out: dict[str, Any] = {"type": type_name(self.type)}
        if self.default is not None:
            out["default"] = self.default
        if self.range is not None:
            out["range"] = [self.range[0], self.range[1]]
        if self.choices is not None:
            out["choices"] = list(self.allowed() or ())
        if self.required:
            out["required"] = True
        for key in ("open_low", "length", "nonempty"):
            if getattr(self, key):
                out[key] = getattr(self, key)
        if self.doc:
            out["doc"] = self.doc
        return out

    @staticmethod
    def from_dict(name: str, data: Any) -> Param:
        """A Param from :meth:`to_dict`'s data; :class:`~shared.errors.FieldError` naming what is wrong."""
        where = f"params.{name}"
        values.known(values.mapping(data, where), _MANIFEST_KEYS, f"{where}.")
        rng = data.get("range")
        if rng is not None:
            rng = tuple(values.numbers(rng, f"{where}.range", 2))
        choices = data.get("choices")
        if choices is not None:
            choices = tuple(values.sequence(choices, f"{where}.choices"))
        length = data.get("length")
        if length is not None:
            length = values.integer(length, f"{where}.length", low=1, high=1000)
        return Param(name, Param.type_from_name(str(data.get("type", "any"))), data.get("default"), rng, choices,
                     str(data.get("doc", "")), bool(data.get("required", False)), bool(data.get("open_low", False)),
                     length, bool(data.get("nonempty", False)))


_MANIFEST_KEYS = ("type", "default", "range", "choices", "required", "doc", "open_low", "length", "nonempty")
