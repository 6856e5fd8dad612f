"""A trial's mission params: a scenario file's ``params:`` (or ``scenarios run --param``), checked
against the mission Block's declared params before any trial runs, and drawn per trial.

Layout (the params the mission's Block declares, by name; ``scenarios/transfer-ctb.yaml``)::

    params:
      from: $world.bag.slot                     # the value the trial's world drew (world section path)
      to: lower-right                           # fixed
      search_budget_s: {uniform: [60, 200]}     # drawn per trial like a world value (uniform, normal,
                                                # lognormal, choice); a named value only with choice

The declarations are the flight's own: the mission's Block (``flight.commands.MISSIONS``) as the
library manifest describes it (:func:`flight.taskforce.manifest.library_manifest`, what the ground
checks a procedure against), each value checked with :class:`shared.params.Param`; a param that
names a slot of the map (``MissionCommand.slots``) must be one of ``ops/map.yaml``'s slots
(:mod:`shared.rack_map`), each a different one, and a stow's target slot (:data:`TARGETS`) empty
in the trial's world. A param neither the file nor ``--param`` names takes the one the task's own
file names (:data:`TASK_FILES`), else the Block's default. A refusal names the file, the field
and the rule (:class:`ScenarioError` raised by the caller's ``in_file``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import yaml

from flight.robot.sim.world_spec import FIELDS, WorldSpec
from scenarios.world_draw import Draw, draw_leaf, parse_leaf
from shared import values
from shared.errors import FieldError
from shared.params import Param
from shared.rack_map import load_rack_map

__all__ = ["STEP_PARAMS", "TARGETS", "TASK_FILES", "ParamsSection", "WorldRef", "declared", "draw_params", "parse_param_arg",
           "parse_params", "format_param_arg", "target_slot"]

ROOT = Path(__file__).resolve().parents[1]
# each task's own scenario file: what `scenarios run TASK` draws its world and takes its params from
TASK_FILES = {"remove-ctb": ROOT / "scenarios" / "remove-ctb-nominal.yaml",
              "inspect-rack": ROOT / "scenarios" / "inspect-rack.yaml",
              "stow-ctb": ROOT / "scenarios" / "stow-ctb.yaml",
              "transfer-ctb": ROOT / "scenarios" / "transfer-ctb.yaml"}
TARGETS = {"stow-ctb": "slot", "transfer-ctb": "to"}  # the param naming the slot a stow puts the bag in
STEP_PARAMS = ("slot",)  # the params a teleoperated step takes (the flight's `step` command): the bag's slot
WORLD_REF = "$world."


@dataclass(frozen=True)
class WorldRef:
    """A param taken from the trial's drawn world: ``path`` is a world field (``bag.slot``)."""

    path: str

    def __str__(self) -> str:
        return f"{WORLD_REF}{self.path}"


ParamsSection = dict[str, Any]  # param name -> fixed value, Draw or WorldRef


@dataclass(frozen=True)
class _Rule:
    """A declared param as :func:`scenarios.world_draw.parse_leaf` checks a value against it;
    ``slots``: the map's slots, for a param that names one."""

    param: Param
    slots: tuple[str, ...] = ()

    @property
    def low(self) -> float:
        return self.param.range[0] if self.param.range else float("-inf")

    @property
    def high(self) -> float:
        return self.param.range[1] if self.param.range else float("inf")

    @property
    def choices(self) -> tuple[Any, ...]:
        return self.slots or self.param.allowed() or ()

    def check(self, value: Any, where: str) -> Any:
        value = self.param.check(value, where)
        if self.slots:
            values.choice(value, where, self.slots)
        return value

    def describe(self) -> str:
        if self.choices:
            return "one of " + ", ".join(str(c) for c in self.choices)
        if self.param.type in (int, float):
            return values.span(self.low, self.high, open_low=self.param.open_low)
        return values.type_words(self.param.type)


@cache
def declared(mission: str) -> dict[str, Param]:
    """The mission Block's declared params, from the flight's library manifest ({} for ping)."""
    from flight.commands import MISSIONS
    from flight.taskforce import REGISTRY
    from flight.taskforce.manifest import library_manifest

    if mission not in MISSIONS:
        return {}
    return dict(library_manifest(REGISTRY).elements[MISSIONS[mission].block].params)


@cache
def _slot_params(mission: str) -> tuple[str, ...]:
    from flight.commands import MISSIONS

    return MISSIONS[mission].slots if mission in MISSIONS else ()


@cache
def _map_slots() -> tuple[str, ...]:
    return tuple(load_rack_map().slots)


def _block(mission: str) -> str:
    from flight.commands import MISSIONS

    return MISSIONS[mission].block if mission in MISSIONS else mission


def _rule(mission: str, name: str) -> _Rule:
    return _Rule(declared(mission)[name], _map_slots() if name in _slot_params(mission) else ())


def parse_params(raw: Any, mission: str, prefix: str = "params.") -> ParamsSection:
    """Check a ``params:`` section against the mission Block's declarations (FieldError naming
    ``prefix + name`` and the rule); fixed slot params must differ."""
    raw = values.mapping({} if raw is None else raw, prefix.rstrip("."))
    known = declared(mission)
    out: ParamsSection = {}
    for name, value in raw.items():
        where = f"{prefix}{name}"
        if name not in known:
            values.fail(where, f"the {_block(mission)} Block declares no such param (its params: {', '.join(known)})"
                        if known else f"{mission} has no mission Block: it takes no params")
        if isinstance(value, str) and value.startswith("$"):
            out[name] = _world_ref(value, where)
        else:
            out[name] = parse_leaf(value, _rule(mission, name), where)
    fixed = {k: v for k, v in out.items() if k in _slot_params(mission) and isinstance(v, str)}
    _distinct(fixed, prefix)
    return out


def _world_ref(text: str, where: str) -> WorldRef:
    path = text[len(WORLD_REF):] if text.startswith(WORLD_REF) else ""
    if path not in FIELDS or "." not in path or path.startswith("markers."):
        named = ", ".join(p for p in FIELDS if "." in p and not p.startswith("markers."))
        values.fail(where, f"a reference is {WORLD_REF}<field> of the trial's world (fields: {named}), got {text!r}")
    return WorldRef(path)


def _distinct(slots: dict[str, Any], prefix: str) -> None:
    seen: dict[Any, str] = {}
    for name, slot in slots.items():
        if slot in seen:
            values.fail(f"{prefix}{name}", f"names {slot}, as {prefix}{seen[slot]} does: the slots must differ")
        seen[slot] = name


def draw_params(section: ParamsSection, mission: str, world: dict[str, Any] | None, seed: int,
                prefix: str = "params.") -> dict[str, Any]:
    """One trial's params: the section over the task file's (:data:`TASK_FILES`), drawn with
    ``seed``, ``$world`` references read from ``world`` (None: the nominal world), each checked
    again; every slot param (given or by default) a different slot, a stow's target empty in
    ``world``. FieldError naming the param (or the world field) and the rule."""
    world = world if world is not None else WorldSpec().to_dict()
    merged = {**_task_section(mission), **section}
    if not merged:
        return {}
    out: dict[str, Any] = {}
    for name, value in merged.items():
        where = f"{prefix}{name}"
        rule = _rule(mission, name)
        if isinstance(value, WorldRef):
            head, key = value.path.split(".", 1)
            drawn = (world.get(head) or {}).get(key)
            try:
                out[name] = rule.check(drawn, where)
            except FieldError as exc:
                values.fail(where, f"{exc.problem} (the world's {value.path}, drawn for seed {seed})")
        else:
            drawn = draw_leaf(value, rule, seed, f"params.{name}")
            if isinstance(value, Draw) and rule.param.type is int:
                drawn = int(round(drawn))
            out[name] = rule.check(drawn, where)
    known = declared(mission)
    _distinct({k: out.get(k, known[k].default) for k in _slot_params(mission)}, prefix)
    target = target_slot(mission, out)
    if target is not None:
        _slot_free(world, target, f"{prefix}{TARGETS[mission]}", f" (drawn for seed {seed})")
    return out


def target_slot(mission: str, params: dict[str, Any]) -> str | None:
    """The slot a stow task puts the bag in (its param, else the Block's default); None for others."""
    name = TARGETS.get(mission)
    if name is None:
        return None
    return params.get(name, declared(mission)[name].default)


def _slot_free(world: dict[str, Any], slot: str, named_by: str, drawn: str) -> None:
    """Refuse a world that fills ``slot``, where a stow is to put the bag: the target bag in it,
    or something else (``others``)."""
    if (world.get("bag") or {}).get("slot") == slot:
        values.fail("world.bag.slot", f"is {slot}, the slot the bag is to be stowed in ({named_by}): the bag must "
                                      f"start elsewhere{drawn}")
    kind = (world.get("others") or {}).get(slot, "empty")
    if kind != "empty":
        values.fail(f"world.others.{slot}", f"is {kind!r}: {slot} is where the bag is to be stowed ({named_by}) and "
                                            f"must be empty{drawn}")


@cache
def _task_section(mission: str) -> ParamsSection:
    """The params the task's own file names ({} for a mission without one)."""
    from scenarios.scenario_file import load_scenario

    path = TASK_FILES.get(mission)
    return load_scenario(path).params if path is not None else {}


def parse_param_arg(text: str, mission: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of ``scenarios run --param``: VALUE as the param's declared type reads it
    (text for a str param; YAML for others: 150, true, [1, 2]) or a ``$world`` reference, as a
    file's ``params:`` would give it; checked as a file's (FieldError naming ``--param NAME``)."""
    name, eq, value = text.partition("=")
    if not eq or not name:
        values.fail("--param", f"expected NAME=VALUE, got {text!r}")
    param = declared(mission).get(name)
    if param is not None and param.type is not str and not value.startswith("$"):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            pass  # the param's rule refuses the text with its own words
    parse_params({name: value}, mission, prefix="--param ")
    return name, value


def format_param_arg(name: str, value: Any) -> str:
    """One drawn param as ``scenarios run --param`` takes it (the inverse of :func:`parse_param_arg`)."""
    return f"{name}={value if isinstance(value, str) else json.dumps(value)}"
