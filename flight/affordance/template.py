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

from flight.geometry import pose_from_rpy_deg
from flight.robot.interface import HandPreset, Pose, Side
from shared import values
from shared.errors import FileFieldError, in_file, read_yaml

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


class TemplateError(FileFieldError):
    """A template file that does not follow the schema: its file, the field and why."""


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


def _section(where: str, d: Any, required: set[str], optional: set[str]) -> Mapping[str, Any]:
    """A mapping with its required keys and no key outside ``required | optional``."""
    values.mapping(d, where)
    values.known(d, required | optional, f"{where}.")
    for key in sorted(required):
        values.required(d, key, f"{where}.")
    return d


def _pose(where: str, d: Mapping[str, Any]) -> Pose:
    return pose_from_rpy_deg(
        np.array(values.numbers(d.get("position", [0, 0, 0]), f"{where}.position", 3)),
        np.array(values.numbers(d.get("rpy_deg", [0, 0, 0]), f"{where}.rpy_deg", 3)),
    )


def _preset(where: str, v: Any) -> HandPreset:
    return HandPreset(values.choice(v, where, [p.value for p in HandPreset]))


def _shape(where: str, d: Any) -> Shape:
    section = _section(where, d, {"name", "shape"}, {"extents", "radius", "length", "position", "rpy_deg"})
    kind = values.choice(section["shape"], f"{where}.shape", ("box", "cylinder", "sphere"))
    dims = {"box": {"extents"}, "cylinder": {"radius", "length"}, "sphere": {"radius"}}[kind]
    _section(where, d, {"name", "shape"} | dims, {"position", "rpy_deg"})
    if kind == "box":
        extents = values.numbers(d["extents"], f"{where}.extents", 3, low=0, open_low=True, unit="m")
        size: tuple[float, ...] = tuple(e / 2 for e in extents)
    elif kind == "cylinder":
        size = (values.number(d["radius"], f"{where}.radius", low=0, open_low=True, unit="m"),
                values.number(d["length"], f"{where}.length", low=0, open_low=True, unit="m") / 2)
    else:
        size = (values.number(d["radius"], f"{where}.radius", low=0, open_low=True, unit="m"),)
    return Shape(values.text(d["name"], f"{where}.name"), kind, size, _pose(where, d))


def _free_yaw(where: str, yaw: Any) -> tuple[float, ...] | Literal["any"]:
    if yaw == "any":
        return "any"
    degrees = values.sequence(yaw, where, of="degrees (or 'any')")
    if not degrees:
        values.fail(where, "must list at least one turn in degrees, or be 'any'")
    return tuple(float(np.deg2rad(v)) for v in values.numbers(degrees, where, len(degrees), unit="deg"))


def _wrench(where: str, d: Any) -> WrenchRange:
    w = _section(where, d, set(), {"force_min", "force_max"})
    low = values.number(w.get("force_min", 0.0), f"{where}.force_min", low=0, unit="N")
    high = w.get("force_max", float("inf"))
    if high != float("inf"):
        high = values.number(high, f"{where}.force_max", low=low, open_low=True, unit="N")
    return WrenchRange(low, float(high))


def _touch(where: str, d: Any) -> TouchExpectation:
    t = _section(where, d, {"pads", "min"}, set())
    pads = values.sequence(t["pads"], f"{where}.pads", of="pads")
    if not pads:
        values.fail(f"{where}.pads", f"must list at least one of {', '.join(TOUCH_PADS)}")
    chosen = tuple(values.choice(p, f"{where}.pads[{i}]", TOUCH_PADS) for i, p in enumerate(pads))
    return TouchExpectation(chosen, values.number(t["min"], f"{where}.min", low=0, open_low=True, unit="N"))


def _waypoint(where: str, d: Any) -> Waypoint:
    d = _section(where, d, {"name", "site", "position", "rpy_deg", "hand", "motion"},
                 {"on_arrival", "effort", "free_yaw", "tolerance", "wrench", "touch"})
    tol = _section(f"{where}.tolerance", d.get("tolerance", {}), set(), {"position", "angle_deg"})
    tolerance = Tolerance(
        values.number(tol.get("position", 0.01), f"{where}.tolerance.position", low=0, open_low=True, unit="m"),
        float(np.deg2rad(values.number(tol.get("angle_deg", 3.0), f"{where}.tolerance.angle_deg", low=0, open_low=True,
                                       unit="deg"))),
    )
    return Waypoint(
        name=values.text(d["name"], f"{where}.name"),
        site=values.choice(d["site"], f"{where}.site", END_EFFECTOR_SITES),
        pose=_pose(where, d),
        hand=_preset(f"{where}.hand", d["hand"]),
        motion=values.choice(d["motion"], f"{where}.motion", MOTIONS),
        tolerance=tolerance,
        on_arrival=_preset(f"{where}.on_arrival", d["on_arrival"]) if "on_arrival" in d else None,
        free_yaw=_free_yaw(f"{where}.free_yaw", d.get("free_yaw", [0.0])),
        wrench=_wrench(f"{where}.wrench", d["wrench"]) if "wrench" in d else None,
        touch=_touch(f"{where}.touch", d["touch"]) if "touch" in d else None,
        effort=values.number(d.get("effort", 1.0), f"{where}.effort", low=0, high=1, open_low=True),
    )


def _waypoint_set(where: str, name: str, d: Any) -> WaypointSet:
    d = _section(where, d, {"waypoints"}, {"description"})
    raw = values.sequence(d["waypoints"], f"{where}.waypoints", of="waypoints")
    if not raw:
        values.fail(f"{where}.waypoints", "must list at least one waypoint")
    wps = tuple(_waypoint(f"{where}.waypoints[{i}]", w) for i, w in enumerate(raw))
    names = [w.name for w in wps]
    if len(set(names)) != len(names):
        values.fail(f"{where}.waypoints", f"duplicate waypoint names {names}")
    sides = {w.side for w in wps}
    if len(sides) != 1:
        values.fail(f"{where}.waypoints", f"all waypoints of a set must use one hand, got {sorted(sides)}")
    return WaypointSet(name, str(d.get("description", "")), wps)


def parse_template(data: Any, *, source: str = "<template>") -> Template:
    """Validate one template document; raises :class:`TemplateError` naming ``source``, the bad
    field and its rule; nothing of a refused document is kept."""
    with in_file(source, TemplateError):
        d = _section("template", data, {"name", "collision", "waypoint_sets"}, {"description"})
        shapes = tuple(_shape(f"collision[{i}]", s)
                       for i, s in enumerate(values.sequence(d["collision"], "collision", of="shapes")))
        sets = values.mapping(d["waypoint_sets"], "waypoint_sets")  # empty for a landmark: seen, never handled
        return Template(
            name=values.text(d["name"], "name"),
            description=str(d.get("description", "")),
            collision=shapes,
            waypoint_sets={str(k): _waypoint_set(f"waypoint_sets.{k}", str(k), v) for k, v in sets.items()},
        )


def load_template(path: str | Path) -> Template:
    """The template file at ``path``, whose ``name`` must be its file's stem."""
    data = read_yaml(path, TemplateError)
    template = parse_template(data, source=str(path))
    if template.name != Path(path).stem:
        raise TemplateError(str(path), "name", f"must equal the file's name {Path(path).stem!r}, got {template.name!r}")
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
