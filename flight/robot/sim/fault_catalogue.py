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

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from flight.robot.sim.faults import (
    BagFriction, BuckleStiff, CameraDropoutFault, DriveDropout, JointFault, MarkerDisplaced, MarkerNoise,
)
from shared.params import Param

__all__ = ["FAULTS", "Applies", "FaultContext", "FaultError", "FaultKind", "fault_kind", "mission_steps"]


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
class FaultContext:
    """What a factory needs besides the fault's parameters."""

    seed: int  # the fault's own random stream
    markers: Mapping[str, Sequence[int]] = field(default_factory=dict)  # object -> its marker ids
    since: float = 0.0  # the mission's start (mission time) for a fault timed from it


Factory = Callable[[dict[str, Any], FaultContext], list[Any]]


@dataclass(frozen=True)
class FaultKind:
    """One fault of the catalogue. ``params``: its parameters by name (:class:`shared.params.Param`,
    ``required`` unless the fault's default applies); ``build`` (for the sim host's faults) makes
    the simulation's fault objects from checked parameters; the others are played by their ``applies``."""

    name: str
    applies: Applies
    params: Mapping[str, Param]
    build: Factory | None = None


def _kind(name: str, applies: Applies, params: Sequence[Param], build: Factory | None = None) -> FaultKind:
    return FaultKind(name, applies, {p.name: p for p in params}, build)


def _number(name: str, low: float, high: float, *, open_low: bool = False, required: bool = True) -> Param:
    return Param(name, float, range=(low, high), open_low=open_low, required=required)


def _vec3(name: str, limit: float, *, required: bool = True) -> Param:
    return Param(name, list, range=(-limit, limit), length=3, required=required)


def mission_steps() -> tuple[str, ...]:
    """The steps of the remove-ctb mission Block, the names a ``flight_crash`` may name."""
    from flight.taskforce.loader import load_spec
    from flight.task_library import MISSION_FILE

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


_SECONDS_MAX = 1e6
_COUNT = Param("count", int, range=(0, 1000), required=True)

FAULTS: dict[str, FaultKind] = {k.name: k for k in (
    # the object's markers stuck offset_m (m, object frame) off where the dictionary says, tilted rot_deg
    _kind("marker_displaced", Applies.WORLD,
          (Param("object", str, required=True, nonempty=True), _vec3("offset_m", 0.5),
           _vec3("rot_deg", 45.0, required=False)), _marker_displaced),
    # per-frame jitter of every marker's rendered pose
    _kind("marker_noise", Applies.WORLD, (_number("std_m", 0.0, 0.1), _number("std_deg", 0.0, 30.0)),
          lambda p, c: [MarkerNoise(std_m=float(p["std_m"]), std_deg=float(p["std_deg"]), share=0.0, seed=c.seed)]),
    # that share of marker frames jumps far off
    _kind("errant_detections", Applies.WORLD, (_number("share", 0.0, 1.0),),
          lambda p, c: [MarkerNoise(std_m=0.0, std_deg=0.0, share=float(p["share"]), seed=c.seed)]),
    # the buckle's button needs force_n to release instead of the world's own force
    _kind("stiff_buckle", Applies.WORLD, (_number("force_n", 0.0, 500.0, open_low=True),),
          lambda p, c: [BuckleStiff(force_n=float(p["force_n"]), seed=c.seed)]),
    # the bag's friction on the shelf
    _kind("bag_friction", Applies.WORLD, (_number("mu", 0.0, 5.0),),
          lambda p, c: [BagFriction(mu=float(p["mu"]), seed=c.seed)]),
    # the first count plans fail
    _kind("plan_failures", Applies.PLANNER, (_COUNT,)),
    # the controller drops that many trajectories part-way (a drive faulting out)
    _kind("exec_failures", Applies.WORLD, (_COUNT,),
          lambda p, c: [DriveDropout(count=int(p["count"]), seed=c.seed)]),
    # a joint faults at_s after the mission's start; the e-stop trips
    _kind("estop_fault", Applies.MISSION, (_number("at_s", 0.0, _SECONDS_MAX),),
          lambda p, c: [JointFault(at_s=float(p["at_s"]), since=c.since, seed=c.seed)]),
    # the cameras deliver nothing for duration_s from start_s after the mission's start
    _kind("camera_dropout", Applies.MISSION,
          (_number("start_s", 0.0, _SECONDS_MAX), _number("duration_s", 0.0, _SECONDS_MAX, open_low=True)),
          lambda p, c: [CameraDropoutFault(start_s=float(p["start_s"]), duration_s=float(p["duration_s"]),
                                           since=c.since, seed=c.seed)]),
    # the link carries nothing either way for duration_s from start_s after the command went up
    _kind("link_outage", Applies.LINK,
          (_number("start_s", 0.0, _SECONDS_MAX), _number("duration_s", 0.0, _SECONDS_MAX, open_low=True))),
    # SIGKILL of the flight after_s after the step's motion began, started again restart_after_s later
    _kind("flight_crash", Applies.RUNNER,
          (Param("step", str, required=True, choices=mission_steps), _number("restart_after_s", 0.0, 3600.0),
           _number("after_s", 0.0, 3600.0, required=False))),
)}


def fault_kind(name: str) -> FaultKind:
    """The catalogue's entry of ``name``; :class:`FaultError` naming the known ones if none."""
    try:
        return FAULTS[name]
    except KeyError:
        raise FaultError(f"unknown fault {name!r}; known: {', '.join(FAULTS)}") from None
