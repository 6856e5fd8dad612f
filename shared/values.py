"""Value rules, checked and worded once: a value's type, range, choices, finiteness and length.

Whatever a person wrote or typed -- a link profile, a scenario file, the object dictionary, a
world section, a Block's parameters (:class:`shared.params.Param`, which the fault catalogue
uses too), an operator's action, a command-line flag -- is checked with these functions, so a
rule reads the same everywhere: ``where: must be ..., got ...``. Each returns the value
converted (an integer where a number is asked becomes a float) or raises
:class:`~shared.errors.FieldError` carrying the field's path; a file's reader names its file
with :func:`shared.errors.in_file`.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping
from typing import Any, NoReturn

from shared.errors import FieldError

__all__ = [
    "choice", "fail", "from_text", "integer", "known", "mapping", "number", "numbers", "of_type", "required", "sequence",
    "shown", "span", "text", "type_words", "within",
]

_TYPE_WORDS: dict[type, str] = {
    float: "a number", int: "an integer", str: "text", bool: "true or false", list: "a list", dict: "a mapping",
    bytes: "bytes", object: "anything",
}
_SHOWN_MAX = 80  # characters of a refused value a message repeats


def from_text(text: str) -> int | float | str:
    """What a person typed on a command line as a value: an integer, else a number, else the
    text itself (which a number's rule then refuses with the rest of its wording)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def fail(where: str, problem: str) -> NoReturn:
    """Refuse the value at ``where`` for ``problem``."""
    raise FieldError(where, problem)


def shown(value: Any) -> str:
    """The value as a message repeats it: its repr, cut short (a message is no place for a payload)."""
    text = repr(value)
    return text if len(text) <= _SHOWN_MAX else text[:_SHOWN_MAX - 3] + "..."


def type_words(types: type | tuple[type, ...]) -> str:
    """What a value of ``types`` is, in words: ``a number``, ``text or an integer``."""
    kinds = types if isinstance(types, tuple) else (types,)
    return " or ".join(_TYPE_WORDS.get(t, t.__name__) for t in kinds)


def span(low: float = -math.inf, high: float = math.inf, *, open_low: bool = False, open_high: bool = False,
         unit: str = "") -> str:
    """A range as the messages write it: ``in [0, 1]``, ``in (0, 500] N``, ``>= 0``, ``> 0``, ``< 5``."""
    if math.isinf(low) and math.isinf(high):
        return "any number"
    if math.isinf(high):
        text = f"{'>' if open_low else '>='} {_bound(low)}"
    elif math.isinf(low):
        text = f"{'<' if open_high else '<='} {_bound(high)}"
    else:
        text = f"in {'(' if open_low else '['}{_bound(low)}, {_bound(high)}{')' if open_high else ']'}"
    return f"{text} {unit}" if unit else text


def _bound(x: float) -> str:
    """A range's end as a person reads it: 86400 and 1000000, not 86400.0 and 1e+06; 0.005."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _bounded(low: float, high: float) -> bool:
    return not (math.isinf(low) and math.isinf(high))


def within(value: float, where: str, low: float = -math.inf, high: float = math.inf, *, open_low: bool = False,
           open_high: bool = False, unit: str = "", hint: str = "") -> None:
    """Refuse a number outside [low, high] (an open end refuses the end itself); ``hint`` says
    how the person may have slipped (``metres, not millimetres``)."""
    if value < low or value > high or (open_low and value == low) or (open_high and value == high):
        fail(where, f"must be {span(low, high, open_low=open_low, open_high=open_high, unit=unit)}, "
                    f"got {shown(value)}" + (f" ({hint})" if hint else ""))


def number(value: Any, where: str, *, low: float = -math.inf, high: float = math.inf, open_low: bool = False,
           open_high: bool = False, unit: str = "", hint: str = "") -> float:
    """A finite number (not a bool) within the range, as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        bounds = f" {span(low, high, open_low=open_low, open_high=open_high, unit=unit)}" if _bounded(low, high) else ""
        fail(where, f"must be a finite number{bounds}, got {shown(value)}")
    within(value, where, low, high, open_low=open_low, open_high=open_high, unit=unit, hint=hint)
    return float(value)


def integer(value: Any, where: str, *, low: float = -math.inf, high: float = math.inf) -> int:
    """An integer (not a bool, not 2.0) within [low, high]."""
    if isinstance(value, bool) or not isinstance(value, int):
        bounds = f" {span(low, high)}" if _bounded(low, high) else ""
        fail(where, f"must be an integer{bounds}, got {shown(value)}")
    within(value, where, low, high)
    return value


def text(value: Any, where: str, *, empty: bool = False) -> str:
    """A string; blank (empty or only spaces) only with ``empty``."""
    if not isinstance(value, str) or (not empty and not value.strip()):
        fail(where, f"must be {'text' if empty else 'non-empty text'}, got {shown(value)}")
    return value


def choice(value: Any, where: str, choices: Iterable[Any]) -> Any:
    """``value`` if it is one of ``choices`` (True is not 1)."""
    options = tuple(choices)
    if not any(value == option and isinstance(value, bool) == isinstance(option, bool) for option in options):
        fail(where, f"must be one of {', '.join(str(o) for o in options)}, got {shown(value)}")
    return value


def of_type(value: Any, where: str, types: type | tuple[type, ...]) -> Any:
    """``value`` if it is of one of ``types`` (``object``: anything). An integer passes where a
    float is asked and becomes one; a bool is never a number."""
    kinds = types if isinstance(types, tuple) else (types,)
    if object in kinds:
        return value
    if float in kinds and int not in kinds and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if (isinstance(value, bool) and bool not in kinds) or not isinstance(value, kinds):
        fail(where, f"must be {type_words(kinds)}, got {shown(value)}")
    return value


def sequence(value: Any, where: str, length: int | None = None, *, of: str = "values") -> list[Any]:
    """A list (or tuple) of ``length`` items (any length if None), as a list."""
    if not isinstance(value, (list, tuple)) or (length is not None and len(value) != length):
        fail(where, f"must be a list of {'' if length is None else f'{length} '}{of}, got {shown(value)}")
    return list(value)


def numbers(value: Any, where: str, length: int, *, low: float = -math.inf, high: float = math.inf,
            open_low: bool = False, unit: str = "", hint: str = "") -> list[float]:
    """A list of ``length`` finite numbers, each within the range (a bad one named ``where[i]``)."""
    items = sequence(value, where, length, of="numbers")
    return [number(v, f"{where}[{i}]", low=low, high=high, open_low=open_low, unit=unit, hint=hint)
            for i, v in enumerate(items)]


def mapping(value: Any, where: str) -> dict[Any, Any]:
    """A mapping (a section of a file)."""
    if not isinstance(value, dict):
        fail(where, f"must be a mapping, got {shown(value)}")
    return value


def known(value: Mapping[Any, Any], allowed: Collection[str], prefix: str = "") -> None:
    """Refuse a key the section does not have (a typo would otherwise leave the default), named
    ``prefix + key``."""
    for key in value:
        if key not in allowed:
            fail(f"{prefix}{key}", f"unknown field (allowed: {', '.join(sorted(allowed))})")


def required(value: Mapping[Any, Any], key: str, prefix: str = "") -> Any:
    """``value[key]``, refused as ``prefix + key: required`` when it is not there."""
    if key not in value:
        fail(f"{prefix}{key}", "required")
    return value[key]
