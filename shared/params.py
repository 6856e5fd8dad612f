"""Declared parameters: a name, a type, a default, a range or choices, and their check.

One home for what a Task's or a Block's parameter accepts: the flight's loader checks a Block
file with it before anything runs, and the ground checks a procedure with the same rules
against the library manifest the flight sent down (:mod:`shared.procedure`), so a value the
ground lets through is one the flight accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["PARAM_TYPES", "Param", "type_name"]

PARAM_TYPES: dict[str, type] = {"int": int, "float": float, "str": str, "bool": bool, "list": list, "dict": dict,
                                "any": object}


def type_name(t: type) -> str:
    """The declared name of a parameter type (``object`` is ``any``)."""
    return next(name for name, known in PARAM_TYPES.items() if known is t)


@dataclass(frozen=True)
class Param:
    """A declared parameter: the loader checks name, type and range before anything runs."""

    name: str
    type: type = float
    default: Any = None
    range: tuple[float, float] | None = None
    choices: tuple[Any, ...] | None = None
    doc: str = ""
    required: bool = False

    def check(self, value: Any) -> Any:
        """The value converted to the declared type, or ValueError saying why not."""
        t = self.type
        if t is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if t is not object and (not isinstance(value, t) or (t in (int, float) and isinstance(value, bool))):
            raise ValueError(f"parameter {self.name!r} must be {t.__name__}, got {type(value).__name__} {value!r}")
        if t is float and not math.isfinite(value):
            raise ValueError(f"parameter {self.name!r} must be finite, got {value!r}")
        if self.range is not None:
            lo, hi = self.range
            if not lo <= value <= hi:
                raise ValueError(f"parameter {self.name!r}={value!r} is out of range [{lo}, {hi}]")
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"parameter {self.name!r}={value!r} is not one of {list(self.choices)}")
        return value

    @staticmethod
    def type_from_name(name: str) -> type:
        if name not in PARAM_TYPES:
            raise ValueError(f"unknown parameter type {name!r} (known: {', '.join(PARAM_TYPES)})")
        return PARAM_TYPES[name]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the library manifest (only what is set)."""
        out: dict[str, Any] = {"type": type_name(self.type)}
        if self.default is not None:
            out["default"] = self.default
        if self.range is not None:
            out["range"] = [self.range[0], self.range[1]]
        if self.choices is not None:
            out["choices"] = list(self.choices)
        if self.required:
            out["required"] = True
        if self.doc:
            out["doc"] = self.doc
        return out

    @staticmethod
    def from_dict(name: str, data: Any) -> Param:
        """A Param from :meth:`to_dict`'s data; ValueError naming what is wrong."""
        if not isinstance(data, dict) or not set(data) <= {"type", "default", "range", "choices", "required", "doc"}:
            raise ValueError(f"parameter {name!r}: must be a mapping of type, default, range, choices, required, doc")
        rng = data.get("range")
        if rng is not None and (not isinstance(rng, list) or len(rng) != 2
                                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in rng)):
            raise ValueError(f"parameter {name!r}: range must be [low, high]")
        choices = data.get("choices")
        if choices is not None and not isinstance(choices, list):
            raise ValueError(f"parameter {name!r}: choices must be a list")
        return Param(name, Param.type_from_name(str(data.get("type", "any"))), data.get("default"),
                     (float(rng[0]), float(rng[1])) if rng is not None else None,
                     tuple(choices) if choices is not None else None, str(data.get("doc", "")),
                     bool(data.get("required", False)))
