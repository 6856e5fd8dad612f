"""Local checks of operator actions before anything is signed or sent.

On a link with minutes of delay a typo costs a round trip (or worse, moves the robot): an
offset in centimetres typed as metres, an angle in radians typed as degrees, an unknown
autonomy level. These checks refuse such input on the ground with a message that says what to
fix; the flight side checks again (it never trusts the ground). Names and limits are
:mod:`shared.operator_vocabulary`'s."""

from __future__ import annotations

import math
from typing import Any

from shared.operator_vocabulary import AUTONOMY_LEVELS, MAX_OFFSET_M, MAX_PLACE_M, MAX_PLACE_RPY_DEG, MAX_ROTATION_DEG

__all__ = ["ActionError", "adjust_params", "place_params", "autonomy_params"]

_LINEAR = ("dx", "dy", "dz")
_ANGULAR = ("droll", "dpitch", "dyaw")


class ActionError(ValueError):
    """An operator action refused locally; nothing was sent."""


def _name(obj: str) -> str:
    if not obj or len(obj) > 64 or not all(c.isalnum() or c in "_-." for c in obj):
        raise ActionError(f"object {obj!r} is not a name (letters, digits, _ - .), e.g. restraint or ctb")
    return obj


def adjust_params(obj: str, **offsets: float) -> dict[str, Any]:
    """The ``params`` of an ``adjust`` action: the object and its template offset in odom axes
    (metres, degrees), each within :data:`MAX_OFFSET_M` / :data:`MAX_ROTATION_DEG`. The offset
    is *set*, not added (all zero puts the template back where perception sees it)."""
    unknown = sorted(set(offsets) - set(_LINEAR + _ANGULAR))
    if unknown:
        raise ActionError(f"unknown offset(s) {unknown}: use {', '.join(_LINEAR + _ANGULAR)}")
    params: dict[str, Any] = {"object": _name(obj)}
    for key in _LINEAR + _ANGULAR:
        value = offsets.get(key, 0.0) or 0.0
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ActionError(f"{key} must be a finite number, got {value!r}")
        limit, unit = (MAX_OFFSET_M, "m") if key in _LINEAR else (MAX_ROTATION_DEG, "deg")
        if abs(value) > limit:
            hint = " (metres: 2 cm is 0.02)" if unit == "m" else " (degrees, not radians)"
            raise ActionError(f"{key}={value:g} {unit} is beyond the {limit:g} {unit} an adjust may move a template{hint}")
        params[key] = float(value)
    return params


def _numbers(name: str, values: object, n: int) -> list[float]:
    if not isinstance(values, (list, tuple)) or len(values) != n or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in values):
        raise ActionError(f"{name} must be {n} finite numbers, got {values!r}")
    return [float(v) for v in values]


def place_params(obj: str, position: object, rpy_deg: object = (0.0, 0.0, 0.0)) -> dict[str, Any]:
    """The ``params`` of a ``place`` action: where the operator sees an object that has no
    template (perception never found its marker), in odom (metres) with roll, pitch, yaw
    (degrees, extrinsic x-y-z), within :data:`MAX_PLACE_M` of odom's origin."""
    pos = _numbers("position", position, 3)
    rpy = _numbers("rpy_deg", rpy_deg, 3)
    if math.hypot(*pos) > MAX_PLACE_M:
        raise ActionError(f"position {pos} is {math.hypot(*pos):.2f} m from odom's origin, beyond the "
                          f"{MAX_PLACE_M:g} m of the work site (metres, not millimetres)")
    if any(abs(a) > MAX_PLACE_RPY_DEG for a in rpy):
        raise ActionError(f"rpy_deg {rpy} must be within +-{MAX_PLACE_RPY_DEG:g} degrees (degrees, not radians)")
    return {"object": _name(obj), "position": pos, "rpy_deg": rpy}


def autonomy_params(level: str) -> dict[str, Any]:
    if level not in AUTONOMY_LEVELS:
        raise ActionError(f"autonomy level {level!r} is not one of {', '.join(AUTONOMY_LEVELS)}")
    return {"level": level}
