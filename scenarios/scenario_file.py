"""Scenario files: which mission, link(s), faults and operator model a sweep runs, from YAML.

A scenario file describes a set of trials the way the paper's experiment does (20 runs of one
command over one link, some with a displaced marker, some with an e-stop fault), so a sweep can
reproduce it or vary it. Layout (``scenarios/remove-ctb-paper.yaml`` is a worked example)::

    name: remove-ctb-paper            # optional, default: the file's stem
    description: free text
    mission: remove-ctb               # ping | remove-ctb | inspect-rack | stow-ctb | transfer-ctb
    params: {slot: $world.bag.slot}   # the mission Block's params: fixed, drawn like a world value, or
                                      # $world.<field> (scenarios/mission_params.py)
    mode: supervisory                 # or a list: [supervisory, teleop]
    link: lunar                       # or links: [lunar, iss]; a name in ops/links or a path
    trials: 20
    seed: 1000                        # trial i uses seed + i, the same in every condition
    time_limit_s: 300                 # mission time limit (simulated seconds)
    compute_scale: 1                  # optional: the flight computer's slowness (planning, IK and
                                      # perception cost this many times their CPU time here)
    trial_timeout_s: 1200             # optional wall-clock limit per trial subprocess
    operator:
      response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
      correction_error_mm: 3.0        # std of the operator's template correction, per axis
      max_interactions: 3
      estop_response: reset           # or abort (the paper: an e-stop ended the attempt)
    faults:
      - name: marker_displaced
        probability: 0.1              # share of trials that get it (drawn from the trial seed)
        params: {object: restraint, offset_m: [0, 0, {uniform: [-0.03, -0.01]}]}
    world:                            # optional: the world each trial draws (scenarios/world_draw.py)
      bag: {sideways_m: {uniform: [-0.05, 0.05]}, size: {choice: [single, half]}}
    reference:                        # optional: figures to compare with (e.g. the paper's)
      source: Seed paper, section V
      success: 0.85
      success_with_help: 0.10
      failed: 0.05

A numeric fault parameter is a number or ``{uniform: [low, high]}``, drawn per trial. Any fault
in a file is checked against the fault catalogue (:data:`FAULTS`, ``flight/robot/sim/fault_catalogue.py``:
names, parameter types and ranges); a bad file
raises :class:`ScenarioError` naming the file and the field. ``format_fault_arg`` and
``parse_fault_arg`` are the one encoding of a fault on the ``scenarios run --fault`` command line
(``name:key=value,key=[x,y,z]``). Without a ``world:`` section every trial runs in the nominal
world; with one, :func:`trial_world` draws each trial's from its seed, and :func:`trial_params`
the params its command gets (those the file does not name come from the task's own file,
:data:`~scenarios.mission_params.TASK_FILES`, else the Block's defaults).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from flight.compute import MAX_COMPUTE_SCALE
from flight.robot.sim.fault_catalogue import FAULTS
from flight.robot.sim.world_spec import WorldError
from scenarios.mission_params import STEP_PARAMS, TASK_FILES, ParamsSection, draw_params, parse_params
from scenarios.world_draw import WorldSection, draw_world, parse_world
from shared import values
from shared.errors import FileFieldError, in_file, read_yaml
from shared.link_profile import LINKS_DIR, ProfileError, load_profile
from shared.operator_vocabulary import ESTOP_RESPONSES, Action
from shared.params import Param

__all__ = [
    "MISSIONS",
    "TASKS",
    "MODES",
    "ScenarioError",
    "Uniform",
    "FaultSpec",
    "ResponseTime",
    "OperatorModel",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "trial_faults",
    "trial_params",
    "trial_world",
    "format_fault_arg",
    "parse_fault_arg",
    "operator_to_dict",
    "load_operator",
]

TASKS = tuple(TASK_FILES)  # the robot's tasks a trial runs in the simulated world, each with its own file
MISSIONS = ("ping", *TASKS)
MODES = ("supervisory", "teleop")
RESPONSE_DISTRIBUTIONS = {
    "fixed": ("value",),
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("median", "sigma"),
}


_TOP_KEYS = {
    "name", "description", "mission", "mode", "link", "links", "trials", "seed", "time_limit_s",
    "trial_timeout_s", "operator", "faults", "reference", "compute_scale", "world", "params",
}


class ScenarioError(FileFieldError):
    """A scenario file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Uniform:
    """A parameter drawn per trial, uniformly in [low, high] (integers inclusive)."""

    low: float
    high: float


@dataclass(frozen=True)
class FaultSpec:
    """A fault that a share (``probability``) of the trials get, with its parameters."""

    name: str
    probability: float
    params: dict[str, Any]


@dataclass(frozen=True)
class ResponseTime:
    """The scripted operator's response time distribution, seconds (never below zero)."""

    distribution: str
    params: dict[str, float]


@dataclass(frozen=True)
class OperatorModel:
    """How the scripted operator answers help requests."""

    response_time_s: ResponseTime = field(
        default_factory=lambda: ResponseTime("lognormal", {"median": 20.0, "sigma": 0.4})
    )
    correction_error_mm: float = 3.0
    max_interactions: int = 3
    estop_response: str = Action.RESET.value  # reset: clear the faults, the robot goes on; abort: the paper's way


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file."""

    source: str
    name: str
    description: str
    mission: str
    modes: tuple[str, ...]
    links: tuple[str, ...]  # as written: names or paths (paths resolved against the file)
    link_paths: tuple[Path, ...]
    trials: int
    seed: int
    time_limit_s: float
    trial_timeout_s: float
    operator: OperatorModel
    faults: tuple[FaultSpec, ...]
    reference: dict[str, Any] | None = None
    compute_scale: float = 1.0  # the flight computer's slowness against this machine
    world: WorldSection | None = None  # None: the nominal world
    params: ParamsSection = field(default_factory=dict)  # the mission's params, fixed, drawn or $world

    @property
    def seeds(self) -> list[int]:
        return [self.seed + i for i in range(self.trials)]


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    data = read_yaml(path, ScenarioError)
    return parse_scenario(data, source=str(path), default_name=path.stem, base_dir=path.parent)


def parse_scenario(
    data: Any, *, source: str = "<memory>", default_name: str = "scenario", base_dir: Path | None = None
) -> Scenario:
    """Validate a scenario's parsed YAML; raises :class:`ScenarioError` on the first fault."""
    with in_file(source, ScenarioError):
        return _scenario(data, source, default_name, base_dir)


def _scenario(data: Any, source: str, default_name: str, base_dir: Path | None) -> Scenario:
    values.known(values.mapping(data, "(top level)"), _TOP_KEYS)
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\ "):
        values.fail("name", f"must be a non-empty word without slashes or spaces, got {name!r}")
    description = values.text(data.get("description", ""), "description", empty=True)
    mission = values.choice(values.required(data, "mission"), "mission", MISSIONS)
    modes = _str_list(data.get("mode", "supervisory"), "mode")
    for i, mode in enumerate(modes):
        values.choice(mode, f"mode[{i}]" if isinstance(data.get("mode"), list) else "mode", MODES)
    if "link" in data and "links" in data:
        values.fail("links", "give either link or links, not both")
    key = "links" if "links" in data else "link"
    links = _str_list(data.get(key, "lunar"), key)
    link_paths = tuple(_link_path(ref, i, key, base_dir) for i, ref in enumerate(links))
    trials = values.integer(data.get("trials", 1), "trials", low=1, high=100_000)
    seed = values.integer(data.get("seed", 0), "seed", low=0, high=2**31 - 1)
    time_limit = values.number(data.get("time_limit_s", 300.0), "time_limit_s", low=0.0, open_low=True)
    timeout_default = max(120.0, 3.0 * time_limit + 60.0)
    trial_timeout = values.number(data.get("trial_timeout_s", timeout_default), "trial_timeout_s", low=0.0,
                                  open_low=True)
    operator = _operator(data.get("operator", {}))
    faults_raw = data.get("faults", []) or []
    if not isinstance(faults_raw, list):
        values.fail("faults", "must be a list of {name, probability, params}")
    faults = tuple(_fault(item, f"faults[{i}]") for i, item in enumerate(faults_raw))
    for i, f in enumerate(faults):
        if f.name == "flight_crash" and "teleop" in modes:
            values.fail(f"faults[{i}]", "flight_crash needs supervisory mode only (a restarted flight resumes the "
                                        "mission Block, not a teleoperated step)")
    reference = _reference(data.get("reference"))
    compute_scale = values.number(data.get("compute_scale", 1.0), "compute_scale", low=0.0, high=MAX_COMPUTE_SCALE)
    try:
        world = parse_world(data["world"], source) if "world" in data else None
    except WorldError as exc:
        raise ScenarioError(exc.source, exc.where, exc.problem) from None
    params = parse_params(data.get("params"), mission)
    if "teleop" in modes:
        for key in params:
            if key not in STEP_PARAMS:
                values.fail(f"params.{key}", f"teleop steps take only {', '.join(STEP_PARAMS)} (mode includes teleop)")
    return Scenario(
        source=source, name=name, description=description.strip(), mission=mission,
        modes=tuple(modes), links=tuple(links), link_paths=link_paths, trials=trials, seed=seed,
        time_limit_s=time_limit, trial_timeout_s=trial_timeout, operator=operator, faults=faults,
        reference=reference, compute_scale=compute_scale, world=world, params=params,
    )


def trial_faults(scenario: Scenario, seed: int) -> list[tuple[str, dict[str, Any]]]:
    """The faults one trial gets, with drawn parameter values; deterministic in the seed.

    Each fault has its own random stream (seed, fault name, occurrence), so adding a fault to
    a file does not change which trials get the others."""
    chosen = []
    seen: dict[str, int] = {}
    for spec in scenario.faults:
        occurrence = seen.get(spec.name, 0)
        seen[spec.name] = occurrence + 1
        rng = np.random.default_rng([seed, zlib.crc32(spec.name.encode()), occurrence])
        if rng.random() >= spec.probability:
            continue
        params = {
            key: _draw(value, FAULTS[spec.name].params[key].type, rng) for key, value in spec.params.items()
        }
        chosen.append((spec.name, params))
    return chosen


def trial_world(scenario: Scenario, seed: int) -> dict[str, Any] | None:
    """The concrete world one trial gets (None: the nominal world); deterministic in the seed.
    A draw that cannot stand in the rack (a bag through its bay's wall) is refused naming the
    file and the field."""
    if scenario.world is None:
        return None
    try:
        return draw_world(scenario.world, seed, scenario.source)
    except WorldError as exc:
        raise ScenarioError(exc.source, exc.where, f"{exc.problem} (drawn for seed {seed})") from None


def trial_params(scenario: Scenario, seed: int, world: dict[str, Any] | None) -> dict[str, Any]:
    """The mission params one trial's command gets (:func:`scenarios.mission_params.draw_params`:
    the file's over its task file's, drawn with the seed, ``$world`` ones from ``world``, the
    trial's :func:`trial_world`); a trial they do not fit is refused naming the file and the field."""
    with in_file(scenario.source, ScenarioError):
        return draw_params(scenario.params, scenario.mission, world, seed)


def format_fault_arg(name: str, params: dict[str, Any]) -> str:
    """One fault as ``scenarios run --fault`` takes it: ``name:key=value,key=[x,y,z]``."""
    parts = []
    for key, value in params.items():
        if isinstance(value, (list, tuple)):
            text = "[" + ",".join(_fmt_number(v) for v in value) + "]"
        elif isinstance(value, str):
            text = value
        else:
            text = _fmt_number(value)
        parts.append(f"{key}={text}")
    return f"{name}:{','.join(parts)}" if parts else name


def parse_fault_arg(text: str) -> tuple[str, dict[str, Any]]:
    """Parse and validate a ``--fault`` argument (the inverse of :func:`format_fault_arg`)."""
    source = f"--fault {text!r}"
    name, _, rest = text.partition(":")
    params: dict[str, Any] = {}
    for item in _split_top(rest) if rest else []:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise ScenarioError(source, item or "(empty)", "expected key=value")
        params[key] = _parse_value(value)
    with in_file(source, ScenarioError):
        checked = _fault({"name": name, "probability": 1.0, "params": params}, "fault")
    return checked.name, checked.params


def load_operator(path: str | Path) -> OperatorModel:
    """Read an operator model file (what ``scenarios run --operator PATH`` takes; the sweep
    writes one per sweep with :func:`operator_to_dict`)."""
    data = read_yaml(path, ScenarioError)
    with in_file(str(path), ScenarioError):
        return _operator(values.mapping(data, "(top level)"), prefix="")


def operator_to_dict(model: OperatorModel) -> dict[str, Any]:
    """The operator model as the YAML that ``scenarios run --operator PATH`` reads."""
    return {
        "response_time_s": {"distribution": model.response_time_s.distribution,
                            **model.response_time_s.params},
        "correction_error_mm": model.correction_error_mm,
        "max_interactions": model.max_interactions,
        "estop_response": model.estop_response,
    }


# --- validation helpers -------------------------------------------------------------------


def _str_list(value: Any, where: str) -> list[str]:
    """One string or a list of them (each named ``where[i]``)."""
    items = value if isinstance(value, list) else [value]
    if not items:
        values.fail(where, "must not be empty")
    for i, item in enumerate(items):
        values.text(item, f"{where}[{i}]" if isinstance(value, list) else where)
    return list(items)


def _link_path(ref: str, index: int, key: str, base_dir: Path | None) -> Path:
    """Resolve a profile reference (name in ops/links, or a path relative to the file)."""
    where = f"{key}[{index}]" if key == "links" else key
    is_path = "/" in ref or ref.endswith((".yaml", ".yml"))
    if is_path:
        path = Path(ref)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
    else:
        path = LINKS_DIR / f"{ref}.yaml"
    try:
        load_profile(path)
    except ProfileError as exc:
        known = ", ".join(sorted(p.stem for p in LINKS_DIR.glob("*.yaml")))
        hint = f" (known profiles: {known})" if not is_path else ""
        values.fail(where, f"link profile {ref!r} is not usable: {exc}{hint}")
    return path.resolve()


def _operator(raw: Any, prefix: str = "operator.") -> OperatorModel:
    raw = values.mapping(raw or {}, prefix.rstrip(".") or "(top level)")
    values.known(raw, {"response_time_s", "correction_error_mm", "max_interactions", "estop_response"}, prefix)
    default = OperatorModel()
    response = default.response_time_s
    if "response_time_s" in raw:
        rt = raw["response_time_s"]
        where = f"{prefix}response_time_s"
        if not isinstance(rt, dict):  # a bare number: a fixed response time
            rt = {"distribution": "fixed", "value": rt}
        dist = values.choice(rt.get("distribution"), f"{where}.distribution", RESPONSE_DISTRIBUTIONS)
        keys = RESPONSE_DISTRIBUTIONS[dist]
        values.known(rt, {"distribution", *keys}, f"{where}.")
        params = {key: values.number(values.required(rt, key, f"{where}."), f"{where}.{key}",
                                     low=0.0, high=3600.0, open_low=key == "median") for key in keys}
        if dist == "uniform" and params["low"] > params["high"]:
            values.fail(f"{where}.high", f"must be >= low ({params['low']:g})")
        response = ResponseTime(dist, params)
    error_mm = values.number(raw.get("correction_error_mm", default.correction_error_mm),
                             f"{prefix}correction_error_mm", low=0.0, high=100.0)
    max_i = values.integer(raw.get("max_interactions", default.max_interactions),
                           f"{prefix}max_interactions", low=0, high=1000)
    estop = values.choice(raw.get("estop_response", default.estop_response), f"{prefix}estop_response",
                          ESTOP_RESPONSES)
    return OperatorModel(response, error_mm, max_i, estop)


def _fault(item: Any, where: str) -> FaultSpec:
    values.known(values.mapping(item, where), {"name", "probability", "params"}, f"{where}.")
    name = values.choice(values.required(item, "name", f"{where}."), f"{where}.name", FAULTS)
    probability = values.number(item.get("probability", 1.0), f"{where}.probability", low=0.0, high=1.0)
    params_raw = values.mapping(item.get("params", {}) or {}, f"{where}.params")
    table = FAULTS[name].params
    values.known(params_raw, set(table), f"{where}.params.")
    params = {}
    for key, spec in table.items():
        here = f"{where}.params.{key}"
        if key in params_raw:
            params[key] = _param(params_raw[key], spec, here)
        elif spec.required:
            values.fail(here, f"required by {name} ({values.type_words(spec.type)})")
    return FaultSpec(name, probability, params)


def _param(value: Any, spec: Param, where: str) -> Any:
    """A fault parameter as a file gives it: a value of the catalogue's rule or, for a number,
    ``{uniform: [low, high]}`` drawn per trial; a list of numbers item by item, each either."""
    if spec.length is not None:
        items = values.sequence(value, where, spec.length, of="numbers")
        item = replace(spec, type=float, length=None)
        return [_param(v, item, f"{where}[{i}]") for i, v in enumerate(items)]
    if spec.type in (int, float) and isinstance(value, dict):
        values.known(value, {"uniform"}, f"{where}.")
        bounds = values.sequence(values.required(value, "uniform", f"{where}."), f"{where}.uniform", 2, of="numbers")
        low, high = (spec.check(b, f"{where}.uniform[{i}]") for i, b in enumerate(bounds))
        if low > high:
            values.fail(f"{where}.uniform", f"low must be <= high, got {bounds!r}")
        return Uniform(low, high)
    return spec.check(value, where)


def _reference(raw: Any) -> dict[str, Any] | None:
    if raw is None:
        return None
    keys = ("success", "success_with_help", "failed")
    values.known(values.mapping(raw, "reference"), {"source", *keys}, "reference.")
    ref: dict[str, Any] = {"source": str(raw.get("source", ""))}
    for key in keys:
        ref[key] = values.number(values.required(raw, key, "reference."), f"reference.{key}", low=0.0, high=1.0)
    if abs(sum(ref[k] for k in keys) - 1.0) > 1e-6:
        values.fail("reference", "the three shares must add up to 1")
    return ref


def _draw(value: Any, kind: type, rng: np.random.Generator) -> Any:
    if isinstance(value, list):
        return [_draw(v, float, rng) for v in value]
    if isinstance(value, Uniform):
        if kind is int:
            return int(rng.integers(int(value.low), int(value.high), endpoint=True))
        return round(float(rng.uniform(value.low, value.high)), 6)
    return value


def _fmt_number(value: float | int) -> str:
    return str(value) if isinstance(value, int) else f"{value:.6g}"


def _split_top(text: str) -> list[str]:
    """Split on commas that are not inside brackets."""
    parts, depth, current = [], 0, ""
    for ch in text:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return parts


def _parse_value(text: str) -> Any:
    if text.startswith("[") and text.endswith("]"):
        return [_parse_value(v.strip()) for v in text[1:-1].split(",")]
    return values.from_text(text)
