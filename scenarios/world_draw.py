"""The ``world:`` section of a scenario file (or a ``scenarios run --world`` file): every world
value fixed or drawn per trial, validated against the ranges of :mod:`flight.robot.sim.world_spec`.

Layout (each leaf a value or ``{uniform: [lo, hi]}``, ``{normal: [mean, std]}``,
``{lognormal: [median, sigma]}``, ``{choice: [a, b, ...]}``; normal and lognormal draws are
clipped to the field's range)::

    world:
      rack: {dx_m: .., dy_m: .., yaw_deg: ..}          # rack one against the map
      rack2: {dx_m: .., dy_m: .., yaw_deg: ..}         # rack two against the map
      bag: {slot: .., size: .., sideways_m: .., depth_m: .., yaw_deg: .., mass_kg: .., friction: ..}
      others: {choice: [empty, box, single, half]}   # every slot of every rack but the bag's; or {slot: ..}
      restraint: {buckle_force_n: .., strap_tension_n: .., cross_z_m: ..}
      markers: {dx_m: .., dy_m: .., rot_deg: ..}      # each marker its own draw; or {id: {..}}
      sensing: {light_intensity: .., ..., encoder_noise_rad: .., odometry_noise_m: ..}

One seed gives one world: each value has its own random stream (seed, field path), so adding a
field leaves the others' draws alone. The drawn world is concrete (:meth:`WorldSpec.to_dict`
layout), and a concrete world is itself a valid section (it draws to itself).
"""

from __future__ import annotations

import json

import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from flight.robot.sim.world_spec import FIELDS, MARKER_FIELDS, SLOTS, WorldError, world_from_dict
from shared import values
from shared.errors import in_file, read_yaml

__all__ = ["Draw", "Rule", "WorldSection", "draw_leaf", "draw_world", "load_world_file", "marker_ids", "parse_leaf",
           "parse_world"]

DISTRIBUTIONS = ("uniform", "normal", "lognormal", "choice")
_SECTIONS = ("rack", "rack2", "bag", "restraint", "sensing")
OBJECTS_YAML = Path(__file__).resolve().parents[1] / "ops" / "objects.yaml"


@dataclass(frozen=True)
class Draw:
    """A value drawn per trial: ``kind`` one of :data:`DISTRIBUTIONS`, its ``args``."""

    kind: str
    args: tuple[Any, ...]


WorldSection = dict[str, Any]  # field path -> value or Draw; "others"/"markers" may be templates


def marker_ids(objects_yaml: Path = OBJECTS_YAML) -> tuple[int, ...]:
    """The printed markers' ids (the object dictionary's)."""
    doc = yaml.safe_load(Path(objects_yaml).read_text()) or {}
    return tuple(sorted(int(m["id"]) for o in (doc.get("objects") or {}).values() for m in o.get("markers") or []))


def parse_world(raw: Any, source: str, prefix: str = "world.") -> WorldSection:
    """Validate a world section; raises :class:`WorldError` naming ``source``, the field and its range."""
    with in_file(source, WorldError):
        return _section(raw, prefix)


def _section(raw: Any, prefix: str) -> WorldSection:
    raw = values.mapping({} if raw is None else raw, prefix.rstrip(".") or "(top level)")
    values.known(raw, {*_SECTIONS, "others", "markers"}, prefix)
    out: WorldSection = {}
    for section in _SECTIONS:
        body = values.mapping(raw.get(section) or {}, f"{prefix}{section}")
        allowed = {p.split(".", 1)[1] for p in FIELDS if p.startswith(f"{section}.")}
        values.known(body, allowed | ({"seed"} if section == "sensing" else set()), f"{prefix}{section}.")
        for key, value in body.items():
            here = f"{prefix}{section}.{key}"
            if key == "seed":
                out["sensing.seed"] = values.integer(value, here)
            else:
                out[f"{section}.{key}"] = parse_leaf(value, FIELDS[f"{section}.{key}"], here)
    if "others" in raw:
        out["others"] = _others(raw["others"], f"{prefix}others")
    if "markers" in raw:
        out["markers"] = _markers(raw["markers"], f"{prefix}markers")
    return out


def draw_world(section: WorldSection, seed: int, source: str, prefix: str = "world.",
               ids: tuple[int, ...] | None = None) -> dict[str, Any]:
    """The concrete world of one trial, every field given (validated, fit in its bay checked)."""
    world: dict[str, Any] = {}
    for path, value in section.items():
        if path in ("others", "markers"):
            continue
        head, key = path.split(".", 1)
        world.setdefault(head, {})[key] = value if path == "sensing.seed" else draw_leaf(value, FIELDS[path], seed, path)
    world.setdefault("sensing", {}).setdefault("seed", seed)
    slot = world.get("bag", {}).get("slot", "lower-middle")
    others = section.get("others")
    if others is not None:
        per_slot = others if isinstance(others, dict) else {s: others for s in SLOTS if s != slot}
        world["others"] = {s: draw_leaf(v, FIELDS["others"], seed, f"others.{s}") for s, v in per_slot.items()}
    markers = section.get("markers")
    if markers is not None:
        per_id = markers if all(isinstance(k, int) for k in markers) else {i: markers for i in (ids or marker_ids())}
        world["markers"] = {str(i): {k: draw_leaf(v, FIELDS[f"markers.{k}"], seed, f"markers.{i}.{k}") for k, v in m.items()}
                            for i, m in per_id.items()}
    return world_from_dict(world, source, prefix).to_dict()


def load_world_file(path: Path, seed: int) -> dict[str, Any]:
    """A ``scenarios run --world FILE`` (YAML or JSON, the section's layout), drawn with ``seed``."""
    source = str(path)
    if Path(path).suffix == ".json":  # JSON as JSON: YAML 1.1 reads a number like -8e-06 as text
        try:
            raw = json.loads(Path(path).read_text())
        except OSError as exc:
            raise WorldError(source, "file", f"cannot read: {exc.strerror or exc}") from exc
        except ValueError as exc:
            raise WorldError(source, "file", f"not valid JSON: {exc}") from exc
    else:
        raw = read_yaml(path, WorldError, "YAML or JSON")
    return draw_world(parse_world(raw, source, ""), seed, source, "")


class Rule(Protocol):
    """What a drawn value is checked against: a world :class:`Field`, or a mission's param
    (:mod:`scenarios.mission_params`). Non-empty ``choices``: a named value, fixed or drawn with
    ``choice``; ``low``/``high`` clip a normal or lognormal draw."""

    low: float
    high: float

    @property
    def choices(self) -> tuple[Any, ...]: ...

    def check(self, value: Any, where: str) -> Any: ...

    def describe(self) -> str: ...


def parse_leaf(value: Any, spec: Rule, where: str) -> Any:
    """A value as a file gives it: fixed (checked) or a :class:`Draw` whose bounds are checked."""
    if not isinstance(value, dict):
        return spec.check(value, where)
    if len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
        values.fail(where, f"a drawn value has one key of {', '.join(DISTRIBUTIONS)}, got {value!r}")
    kind, args = next(iter(value.items()))
    here = f"{where}.{kind}"
    if not isinstance(args, list) or not args:
        values.fail(here, f"must be a non-empty list, got {args!r}")
    if kind == "choice":
        return Draw(kind, tuple(spec.check(a, f"{here}[{i}]") for i, a in enumerate(args)))
    if spec.choices:
        values.fail(here, f"a named value is fixed or drawn with choice ({spec.describe()})")
    values.sequence(args, here, 2, of="numbers")
    first = spec.check(args[0], f"{here}[0]")
    if kind == "uniform":
        second = spec.check(args[1], f"{here}[1]")
        if first > second:
            values.fail(here, f"low must be <= high, got {args!r}")
    else:
        second = values.number(args[1], f"{here}[1]", low=0.0)
        if kind == "lognormal" and first <= 0:
            values.fail(f"{here}[0]", f"the median must be > 0, got {first!r}")
    return Draw(kind, (first, second))


def _others(raw: Any, where: str) -> Any:
    if isinstance(raw, dict) and not (len(raw) == 1 and next(iter(raw)) in DISTRIBUTIONS):
        for slot in raw:
            if slot not in SLOTS:
                values.fail(f"{where}.{slot}", f"no such slot; slots: {', '.join(SLOTS)}")
        return {slot: parse_leaf(v, FIELDS["others"], f"{where}.{slot}") for slot, v in raw.items()}
    return parse_leaf(raw, FIELDS["others"], where)


def _markers(raw: Any, where: str) -> dict[Any, Any]:
    values.mapping(raw, where)
    if all(k in MARKER_FIELDS for k in raw):
        return {k: parse_leaf(v, FIELDS[f"markers.{k}"], f"{where}.{k}") for k, v in raw.items()}
    known = marker_ids()
    out: dict[Any, Any] = {}
    for key, body in raw.items():
        try:
            mid = int(key)
        except (TypeError, ValueError):
            values.fail(f"{where}.{key}", f"must be one of {', '.join(MARKER_FIELDS)} (every marker) or a marker id")
        if mid not in known:
            values.fail(f"{where}.{key}", f"no marker {mid} in {OBJECTS_YAML.name} (ids: {list(known)})")
        values.known(values.mapping(body, f"{where}.{key}"), set(MARKER_FIELDS), f"{where}.{key}.")
        out[mid] = {k: parse_leaf(v, FIELDS[f"markers.{k}"], f"{where}.{key}.{k}") for k, v in body.items()}
    return out


def draw_leaf(value: Any, spec: Rule, seed: int, path: str) -> Any:
    """One trial's value of a :func:`parse_leaf` result, from its own stream (seed, ``path``)."""
    if not isinstance(value, Draw):
        return value
    rng = np.random.default_rng([seed, zlib.crc32(b"world"), zlib.crc32(path.encode())])
    a, b = value.args[0], value.args[-1]
    if value.kind == "choice":
        return value.args[int(rng.integers(len(value.args)))]
    if value.kind == "uniform":
        x = rng.uniform(a, b)
    elif value.kind == "normal":
        x = rng.normal(a, b)
    else:
        x = a * math.exp(rng.normal(0.0, b))
    return round(float(np.clip(x, spec.low, spec.high)), 6)


