"""Affordance Template files: an object's collision geometry and its named waypoint sets.

One YAML file per object kind in ``flight/affordance/library/`` (a new object needs only a new
file). Everything is in the object frame of docs/contracts.md (origin at the object's centre,
+x out of its front face, +z up). Schema::

    name: ctb                              # must equal the file stem
    description: free text
    collision:                             # planning-scene geometry, object frame
      - {name: body, shape: box, extents: [0.25, 0.5, 0.42], position: [0, 0, 0], rpy_deg: [0, 0, 0]}
      - {name: knob, shape: cylinder, radius: 0.01, length: 0.02, position: [...]}
      - {name: ball, shape: sphere, radius: 0.02, position: [...]}
    waypoint_sets:
      front_handle_right:                  # several sets per object
        description: free text
        waypoints:                         # executed in order
          - name: pregrasp
            site: r_palm                   # end-effector frame (one side per set)
            position: [0.2, 0, 0]          # site origin in the object frame, m
            rpy_deg: [0, -90, 0]           # site orientation in the object frame (scipy "xyz")
            hand: open                     # preset held while moving to this waypoint
            on_arrival: power              # optional preset commanded once there
            effort: 0.5                    # optional grip effort 0..1 (default 1) of this waypoint's
                                           #   preset commands (hand and on_arrival): a soft hook
                                           #   holds a handle without crushing what is under it
            motion: free                   # free (joint-space plan) | approach | pull | retreat
            free_yaw: [0, 180]             # optional: equally good turns (deg) about the site's +z,
                                           #   or "any" for a continuous symmetry (a button)
            tolerance: {position: 0.01, angle_deg: 3}
            wrench: {force_min: 0, force_max: 40}   # optional, N, wrist force magnitude expected
            touch: {pads: [palm, index], min: 1.0}  # optional, N, summed over pads, on arrival

``approach``, ``pull`` and ``retreat`` are straight Cartesian lines from the previous waypoint
(or from where the hand is, for a first waypoint); on them the hand may touch this object.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np
import yaml

from flight.geometry import pose_from_rpy_deg
from flight.robot.interface import HandPreset, Pose, Side

__all__ = [
    "TemplateError",
    "Shape",
    "Tolerance",
    "WrenchRange",
    "TouchExpectation",
    "Waypoint",
    "WaypointSet",
    "Template",
    "TemplateLibrary",
    "load_template",
    "parse_template",
    "LIBRARY_DIR",
    "MOTIONS",
]

LIBRARY_DIR = Path(__file__).resolve().parent / "library"
Motion = Literal["free", "approach", "pull", "retreat", "lift"]
MOTIONS: tuple[str, ...] = ("free", "approach", "pull", "retreat", "lift")
# End-effector sites of docs/contracts.md; the planner checks them against the model too.
END_EFFECTOR_SITES = {"r_palm": "right", "l_palm": "left", "r_point": "right", "l_point": "left"}
TOUCH_PADS = ("palm", "thumb", "index", "middle", "ring", "little")


class TemplateError(ValueError):
    """A template file that does not follow the schema; the message says where and why."""


@dataclass(frozen=True)
class Shape:
    """One collision primitive. ``size`` is in MuJoCo's convention (half extents for a box;
    radius and half length for a cylinder; radius for a sphere)."""

    name: str
    kind: Literal["box", "cylinder", "sphere"]
    size: tuple[float, ...]
    pose: Pose


@dataclass(frozen=True)
class Tolerance:
    position: float = 0.01  # m
    angle: float = float(np.deg2rad(3.0))  # rad


@dataclass(frozen=True)
class WrenchRange:
    """Expected wrist force magnitude (N) while moving to the waypoint and on arrival."""

    force_min: float = 0.0
    force_max: float = float("inf")

    def contains(self, force: float) -> bool:
        return self.force_min <= force <= self.force_max


@dataclass(frozen=True)
class TouchExpectation:
    pads: tuple[str, ...]
    min: float  # N, summed over ``pads``


@dataclass(frozen=True)
class Waypoint:
    name: str
    site: str
    pose: Pose  # site pose in the object frame
    hand: HandPreset
    motion: Motion
    tolerance: Tolerance
    on_arrival: HandPreset | None = None
    free_yaw: tuple[float, ...] | Literal["any"] = (0.0,)  # rad about the site's +z
    wrench: WrenchRange | None = None
    touch: TouchExpectation | None = None
    effort: float = 1.0  # grip effort of this waypoint's preset commands, 0..1

    @property
    def side(self) -> Side:
        return END_EFFECTOR_SITES[self.site]  # type: ignore[return-value]

    @property
    def cartesian(self) -> bool:
        return self.motion != "free"

    @property
    def compliant(self) -> bool:
        """A contact motion, run soft; a ``lift`` is a straight line too, but the arm must hold
        up what the hand carries at its full stiffness."""
        return self.cartesian and self.motion != "lift"


@dataclass(frozen=True)
class WaypointSet:
    name: str
    description: str
    waypoints: tuple[Waypoint, ...]

    @property
    def side(self) -> Side:
        return self.waypoints[0].side


@dataclass(frozen=True)
class Template:
    name: str
    description: str
    collision: tuple[Shape, ...]
    waypoint_sets: Mapping[str, WaypointSet]

    def waypoint_set(self, name: str) -> WaypointSet:
        try:
            return self.waypoint_sets[name]
        except KeyError:
            raise KeyError(
                f"template {self.name!r} has no waypoint set {name!r}; "
                f"it has {sorted(self.waypoint_sets)}"
            ) from None


# ----------------------------------------------------------------------------- parsing


def _keys(where: str, d: Any, required: set[str], optional: set[str]) -> Mapping[str, Any]:
    if not isinstance(d, Mapping):
        raise TemplateError(f"{where}: expected a mapping, got {type(d).__name__}")
    missing = required - d.keys()
    if missing:
        raise TemplateError(f"{where}: missing {sorted(missing)}")
    unknown = set(d) - required - optional
    if unknown:
        raise TemplateError(f"{where}: unknown keys {sorted(unknown)} (allowed: {sorted(required | optional)})")
    return d


def _vec(where: str, v: Any, n: int) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise TemplateError(f"{where}: expected {n} numbers, got {v!r}") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise TemplateError(f"{where}: expected {n} finite numbers, got {v!r}")
    return a


def _pos(where: str, v: Any, *, minimum: float = 0.0) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= minimum:
        raise TemplateError(f"{where}: expected a number > {minimum}, got {v!r}")
    return float(v)


def _pose(where: str, d: Mapping[str, Any]) -> Pose:
    return pose_from_rpy_deg(
        _vec(f"{where}.position", d.get("position", [0, 0, 0]), 3),
        _vec(f"{where}.rpy_deg", d.get("rpy_deg", [0, 0, 0]), 3),
    )


def _preset(where: str, v: Any) -> HandPreset:
    try:
        return HandPreset(v)
    except ValueError:
        raise TemplateError(f"{where}: unknown hand preset {v!r} (known: {[p.value for p in HandPreset]})") from None


def _shape(where: str, d: Any) -> Shape:
    d = _keys(where, d, {"name", "shape"}, {"extents", "radius", "length", "position", "rpy_deg"})
    kind = d["shape"]
    if kind == "box":
        _keys(where, d, {"name", "shape", "extents"}, {"position", "rpy_deg"})
        ext = _vec(f"{where}.extents", d["extents"], 3)
        if np.any(ext <= 0):
            raise TemplateError(f"{where}.extents: must be > 0, got {d['extents']!r}")
        size: tuple[float, ...] = tuple(float(e) / 2 for e in ext)
    elif kind == "cylinder":
        _keys(where, d, {"name", "shape", "radius", "length"}, {"position", "rpy_deg"})
        size = (_pos(f"{where}.radius", d["radius"]), _pos(f"{where}.length", d["length"]) / 2)
    elif kind == "sphere":
        _keys(where, d, {"name", "shape", "radius"}, {"position", "rpy_deg"})
        size = (_pos(f"{where}.radius", d["radius"]),)
    else:
        raise TemplateError(f"{where}.shape: expected box, cylinder or sphere, got {kind!r}")
    return Shape(str(d["name"]), kind, size, _pose(where, d))


def _waypoint(where: str, d: Any) -> Waypoint:
    d = _keys(
        where,
        d,
        {"name", "site", "position", "rpy_deg", "hand", "motion"},
        {"on_arrival", "effort", "free_yaw", "tolerance", "wrench", "touch"},
    )
    site = d["site"]
    if site not in END_EFFECTOR_SITES:
        raise TemplateError(f"{where}.site: {site!r} is not an end-effector site {sorted(END_EFFECTOR_SITES)}")
    motion = d["motion"]
    if motion not in MOTIONS:
        raise TemplateError(f"{where}.motion: expected one of {list(MOTIONS)}, got {motion!r}")
    tol = _keys(f"{where}.tolerance", d.get("tolerance", {}), set(), {"position", "angle_deg"})
    tolerance = Tolerance(
        _pos(f"{where}.tolerance.position", tol.get("position", 0.01)),
        float(np.deg2rad(_pos(f"{where}.tolerance.angle_deg", tol.get("angle_deg", 3.0)))),
    )
    yaw = d.get("free_yaw", [0.0])
    if yaw == "any":
        free_yaw: tuple[float, ...] | Literal["any"] = "any"
    else:
        if not isinstance(yaw, list) or not yaw:
            raise TemplateError(f"{where}.free_yaw: expected a list of degrees or 'any', got {yaw!r}")
        free_yaw = tuple(float(np.deg2rad(v)) for v in _vec(f"{where}.free_yaw", yaw, len(yaw)))
    wrench = None
    if "wrench" in d:
        w = _keys(f"{where}.wrench", d["wrench"], set(), {"force_min", "force_max"})
        wrench = WrenchRange(float(w.get("force_min", 0.0)), float(w.get("force_max", float("inf"))))
        if not 0 <= wrench.force_min < wrench.force_max:
            raise TemplateError(f"{where}.wrench: need 0 <= force_min < force_max, got {d['wrench']!r}")
    touch = None
    if "touch" in d:
        t = _keys(f"{where}.touch", d["touch"], {"pads", "min"}, set())
        pads = tuple(t["pads"]) if isinstance(t["pads"], list) else ()
        if not pads or any(p not in TOUCH_PADS for p in pads):
            raise TemplateError(f"{where}.touch.pads: expected a list from {list(TOUCH_PADS)}, got {t['pads']!r}")
        touch = TouchExpectation(pads, _pos(f"{where}.touch.min", t["min"]))
    effort = d.get("effort", 1.0)
    if isinstance(effort, bool) or not isinstance(effort, (int, float)) or not 0.0 < effort <= 1.0:
        raise TemplateError(f"{where}.effort: expected a grip effort in (0, 1], got {effort!r}")
    return Waypoint(
        name=str(d["name"]),
        site=site,
        pose=_pose(where, d),
        hand=_preset(f"{where}.hand", d["hand"]),
        motion=motion,
        tolerance=tolerance,
        on_arrival=_preset(f"{where}.on_arrival", d["on_arrival"]) if "on_arrival" in d else None,
        free_yaw=free_yaw,
        wrench=wrench,
        touch=touch,
        effort=float(effort),
    )


def _waypoint_set(where: str, name: str, d: Any) -> WaypointSet:
    d = _keys(where, d, {"waypoints"}, {"description"})
    raw = d["waypoints"]
    if not isinstance(raw, list) or not raw:
        raise TemplateError(f"{where}.waypoints: expected a non-empty list")
    wps = tuple(_waypoint(f"{where}.waypoints[{i}]", w) for i, w in enumerate(raw))
    names = [w.name for w in wps]
    if len(set(names)) != len(names):
        raise TemplateError(f"{where}: duplicate waypoint names {names}")
    sides = {w.side for w in wps}
    if len(sides) != 1:
        raise TemplateError(f"{where}: all waypoints of a set must use one hand, got {sorted(sides)}")
    return WaypointSet(name, str(d.get("description", "")), wps)


def parse_template(data: Any, *, source: str = "<template>") -> Template:
    """Validate one template document; raises :class:`TemplateError` naming the bad field."""
    d = _keys(source, data, {"name", "collision", "waypoint_sets"}, {"description"})
    if not isinstance(d["collision"], list):
        raise TemplateError(f"{source}.collision: expected a list of shapes")
    shapes = tuple(_shape(f"{source}.collision[{i}]", s) for i, s in enumerate(d["collision"]))
    sets = d["waypoint_sets"]
    if not isinstance(sets, Mapping) or not sets:
        raise TemplateError(f"{source}.waypoint_sets: expected a non-empty mapping")
    return Template(
        name=str(d["name"]),
        description=str(d.get("description", "")),
        collision=shapes,
        waypoint_sets={str(k): _waypoint_set(f"{source}.waypoint_sets.{k}", str(k), v) for k, v in sets.items()},
    )


def load_template(path: str | Path) -> Template:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise TemplateError(f"{path}: not valid YAML: {e}") from None
    template = parse_template(data, source=path.name)
    if template.name != path.stem:
        raise TemplateError(f"{path}: name {template.name!r} must equal the file name {path.stem!r}")
    return template


class TemplateLibrary:
    """All templates of a directory, loaded and validated up front (bad files fail loudly)."""

    def __init__(self, directory: str | Path = LIBRARY_DIR) -> None:
        self.directory = Path(directory)
        self._templates = {p.stem: load_template(p) for p in sorted(self.directory.glob("*.yaml"))}

    def names(self) -> list[str]:
        return sorted(self._templates)

    def get(self, name: str) -> Template:
        try:
            return self._templates[name]
        except KeyError:
            raise KeyError(f"no template {name!r} in {self.directory}; known: {self.names()}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._templates
