"""The fault catalogue: every fault the harness can inject, by name, with its parameters (type
and physical range), where it is applied and the factory that makes the simulation's fault.

It is the one home of the fault vocabulary: scenario files and ``scenarios run --fault`` check
against it, the runner reads from it which faults it plays itself (the link's outages, the
flight's crash), and the sim host builds the world's faults with it. A parameter's name here is
the field's name in the fault's class (``faults.py``), so a value goes from the scenario file to
the simulation under one name. Ranges are what is physically sensible for the rack scene, so a
typo (cm written as m, a share of 30 instead of 0.3) is refused early. Harness side only: the
autonomy never imports it (a test enforces it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal

from flight.robot.sim.faults import (
    BagFriction, BuckleStiff, CameraDropoutFault, DriveDropout, JointFault, MarkerDisplaced, MarkerNoise,
)

__all__ = ["FAULTS", "Applies", "FaultContext", "FaultError", "FaultKind", "Param", "fault_kind", "mission_steps"]


class FaultError(ValueError):
    """A fault the harness asked for that this world cannot make."""


class Applies(StrEnum):
    """Where a fault is applied, and so who reads its entry to play it."""

    WORLD = "world"  # the sim host builds it into the world from the start
    MISSION = "mission"  # the sim host arms it when the mission starts (its times count from then)
    PLANNER = "planner"  # the sim host's planner wrapper (flight/simhost.py FaultyPlanner)
    LINK = "link"  # the runner adds it to the trial's link profile; the link emulator plays it
    RUNNER = "runner"  # the runner plays it itself (scenarios/crash.py)

    @property
    def by_sim_host(self) -> bool:
        return self in (Applies.WORLD, Applies.MISSION, Applies.PLANNER)


@dataclass(frozen=True)
class Param:
    """One fault parameter's type and allowed range."""

    kind: Literal["float", "int", "str", "vec3"]
    low: float = -math.inf
    high: float = math.inf
    open_low: bool = False  # low itself is refused
    optional: bool = False  # may be left out (the fault's default applies)
    choices: Callable[[], tuple[str, ...]] | None = None  # a str's allowed values (read when checked)


@dataclass(frozen=True)
class FaultContext:
    """What a factory needs besides the fault's parameters."""

    seed: int  # the fault's own random stream
    markers: Mapping[str, Sequence[int]] = field(default_factory=dict)  # object -> its marker ids
    since: float = 0.0  # the mission's start (mission time) for a fault timed from it


Factory = Callable[[dict[str, Any], FaultContext], list[Any]]


@dataclass(frozen=True)
class FaultKind:
    """One fault of the catalogue. ``build`` (for the sim host's faults) makes the simulation's
    fault objects from checked parameters; the others are played by their ``applies``."""

    name: str
    applies: Applies
    params: Mapping[str, Param]
    build: Factory | None = None


def mission_steps() -> tuple[str, ...]:
    """The steps of the remove-ctb mission Block, the names a ``flight_crash`` may name."""
    from flight.taskforce.loader import load_spec
    from flight.tasks import MISSION_FILE

    return tuple(load_spec(MISSION_FILE, check=False).children)


def _vec(value: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in value)
    return (x, y, z)


def _marker_displaced(p: dict[str, Any], ctx: FaultContext) -> list[Any]:
    obj = p["object"]
    if obj not in ctx.markers:
        raise FaultError(f"marker_displaced: no object {obj!r} in the object dictionary "
                         f"(known: {', '.join(sorted(ctx.markers))})")
    rot = _vec(p.get("rot_deg", (0.0, 0.0, 0.0)))
    return [MarkerDisplaced(mid, offset_m=_vec(p["offset_m"]), rot_deg=rot, seed=ctx.seed) for mid in ctx.markers[obj]]


_SECONDS = Param("float", 0.0, 1e6)
_DURATION = Param("float", 0.0, 1e6, open_low=True)
_COUNT = Param("int", 0, 1000)

FAULTS: dict[str, FaultKind] = {k.name: k for k in (
    # the object's markers stuck offset_m (m, object frame) off where the dictionary says, tilted rot_deg
    FaultKind("marker_displaced", Applies.WORLD,
              {"object": Param("str"), "offset_m": Param("vec3", -0.5, 0.5),
               "rot_deg": Param("vec3", -45.0, 45.0, optional=True)}, _marker_displaced),
    # per-frame jitter of every marker's rendered pose
    FaultKind("marker_noise", Applies.WORLD, {"std_m": Param("float", 0.0, 0.1), "std_deg": Param("float", 0.0, 30.0)},
              lambda p, c: [MarkerNoise(std_m=float(p["std_m"]), std_deg=float(p["std_deg"]), share=0.0, seed=c.seed)]),
    # that share of marker frames jumps far off
    FaultKind("errant_detections", Applies.WORLD, {"share": Param("float", 0.0, 1.0)},
              lambda p, c: [MarkerNoise(std_m=0.0, std_deg=0.0, share=float(p["share"]), seed=c.seed)]),
    # the buckle's button needs force_n to release instead of the world's own force
    FaultKind("stiff_buckle", Applies.WORLD, {"force_n": Param("float", 0.0, 500.0, open_low=True)},
              lambda p, c: [BuckleStiff(force_n=float(p["force_n"]), seed=c.seed)]),
    # the bag's friction on the shelf
    FaultKind("bag_friction", Applies.WORLD, {"mu": Param("float", 0.0, 5.0)},
              lambda p, c: [BagFriction(mu=float(p["mu"]), seed=c.seed)]),
    # the first count plans fail
    FaultKind("plan_failures", Applies.PLANNER, {"count": _COUNT}),
    # the controller drops that many trajectories part-way (a drive faulting out)
    FaultKind("exec_failures", Applies.WORLD, {"count": _COUNT},
              lambda p, c: [DriveDropout(count=int(p["count"]), seed=c.seed)]),
    # a joint faults at_s after the mission's start; the e-stop trips
    FaultKind("estop_fault", Applies.MISSION, {"at_s": _SECONDS},
              lambda p, c: [JointFault(at_s=float(p["at_s"]), since=c.since, seed=c.seed)]),
    # the cameras deliver nothing for duration_s from start_s after the mission's start
    FaultKind("camera_dropout", Applies.MISSION, {"start_s": _SECONDS, "duration_s": _DURATION},
              lambda p, c: [CameraDropoutFault(start_s=float(p["start_s"]), duration_s=float(p["duration_s"]),
                                               since=c.since, seed=c.seed)]),
    # the link carries nothing either way for duration_s from start_s after the command went up
    FaultKind("link_outage", Applies.LINK, {"start_s": _SECONDS, "duration_s": _DURATION}),
    # SIGKILL of the flight after_s after the step's motion began, started again restart_after_s later
    FaultKind("flight_crash", Applies.RUNNER,
              {"step": Param("str", choices=mission_steps), "restart_after_s": Param("float", 0.0, 3600.0),
               "after_s": Param("float", 0.0, 3600.0, optional=True)}),
)}


def fault_kind(name: str) -> FaultKind:
    """The catalogue's entry of ``name``; :class:`FaultError` naming the known ones if none."""
    try:
        return FAULTS[name]
    except KeyError:
        raise FaultError(f"unknown fault {name!r}; known: {', '.join(FAULTS)}") from None
