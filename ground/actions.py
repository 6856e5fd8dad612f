"""Local checks of operator actions before anything is signed or sent.

On a link with minutes of delay a typo costs a round trip (or worse, moves the robot): an
offset in centimetres typed as metres, an angle in radians typed as degrees, an unknown
autonomy level. These checks refuse such input on the ground with a message that says what to
fix; the flight side checks again (it never trusts the ground). Names and limits are
:mod:`shared.operator_vocabulary`'s, the rules and their wording :mod:`shared.values`'."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from typing import Any, ParamSpec

from shared import values
from shared.errors import FieldError
from shared.operator_vocabulary import AUTONOMY_LEVELS, MAX_OFFSET_M, MAX_PLACE_M, MAX_PLACE_RPY_DEG, MAX_ROTATION_DEG

__all__ = ["OFFSET_AXES", "ActionError", "adjust_params", "autonomy_params", "offsets", "place_params"]

_LINEAR = ("dx", "dy", "dz")
_ANGULAR = ("droll", "dpitch", "dyaw")
OFFSET_AXES = _LINEAR + _ANGULAR  # an adjust's offset: metres, then degrees
_P = ParamSpec("_P")


class ActionError(FieldError):
    """An operator action refused locally; nothing was sent."""


def _local(make: Callable[_P, dict[str, Any]]) -> Callable[_P, dict[str, Any]]:
    """The checked values, or :class:`ActionError` for the one that breaks its rule."""
    @functools.wraps(make)
    def checked(*args: _P.args, **kw: _P.kwargs) -> dict[str, Any]:
        try:
            return make(*args, **kw)
        except FieldError as exc:
            raise ActionError(exc.where, exc.problem) from None
    return checked


def _name(obj: str) -> str:
    if not obj or len(obj) > 64 or not all(c.isalnum() or c in "_-." for c in obj):
        values.fail("object", f"{obj!r} is not a name (letters, digits, _ - .), e.g. restraint or ctb")
    return obj


@_local
def offsets(given: Mapping[str, Any]) -> dict[str, float]:
    """An offset by :data:`OFFSET_AXES` (an axis left out is 0), each axis within
    :data:`MAX_OFFSET_M` / :data:`MAX_ROTATION_DEG`."""
    values.known(given, OFFSET_AXES)
    out = {}
    for key in _LINEAR:
        out[key] = values.number(given.get(key, 0.0) or 0.0, key, low=-MAX_OFFSET_M, high=MAX_OFFSET_M, unit="m",
                                 hint="the most an adjust may move a template; metres: 2 cm is 0.02")
    for key in _ANGULAR:
        out[key] = values.number(given.get(key, 0.0) or 0.0, key, low=-MAX_ROTATION_DEG, high=MAX_ROTATION_DEG,
                                 unit="deg", hint="the most an adjust may turn a template; degrees, not radians")
    return out


@_local
def adjust_params(obj: str, **offset: float) -> dict[str, Any]:
    """The ``params`` of an ``adjust`` action: the object and its template offset in odom axes
    (metres, degrees), see :func:`offsets`. The offset is *set*, not added (all zero puts the
    template back where perception sees it)."""
    return {"object": _name(obj), **offsets(offset)}


@_local
def place_params(obj: str, position: object, rpy_deg: object = (0.0, 0.0, 0.0)) -> dict[str, Any]:
    """The ``params`` of a ``place`` action: where the operator sees an object that has no
    template (perception never found its marker), in odom (metres) with roll, pitch, yaw
    (degrees, extrinsic x-y-z), within :data:`MAX_PLACE_M` of odom's origin."""
    pos = values.numbers(position, "position", 3)
    rpy = values.numbers(rpy_deg, "rpy_deg", 3, low=-MAX_PLACE_RPY_DEG, high=MAX_PLACE_RPY_DEG, unit="deg",
                         hint="degrees, not radians")
    if math.hypot(*pos) > MAX_PLACE_M:
        values.fail("position", f"{pos} is {math.hypot(*pos):.2f} m from odom's origin, beyond the "
                                f"{MAX_PLACE_M:g} m of the work site (metres, not millimetres)")
    return {"object": _name(obj), "position": pos, "rpy_deg": rpy}


@_local
def autonomy_params(level: str) -> dict[str, Any]:
    return {"level": values.choice(level, "autonomy level", AUTONOMY_LEVELS)}
