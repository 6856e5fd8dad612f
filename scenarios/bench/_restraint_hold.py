"""How hard the restraint holds the bag, latched and released: pulls in the simulation, no hand.

A pull is a force at a point of the bag (MuJoCo ``xfrc_applied`` on the bag's body, with the
torque the point's lever adds), ramped up and held; the bag's motion is read from the oracle.

* ``latched_hold_n``: the worst case, over the handles and outward directions, of the largest
  pull the latched bag resists with less than ``MAX_MOVE_M`` and ``MAX_TURN_DEG`` of motion
  (bisection per case, up to ``MAX_PULL_N``).
* ``released_hold_n``: the outward force at the bag's centre of mass that starts the released bag
  (button pressed, strap wound in) moving, minus the same for the free bag (no restraint at all).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.world import World, build_world

__all__ = [
    "DIRECTIONS", "HoldCase", "MAX_MOVE_M", "MAX_TURN_DEG", "handles", "hold_figures", "latched_cases", "pull",
    "release", "released_hold", "start_force",
]

WorldFactory = Callable[[], World]

MAX_MOVE_M = 0.01
MAX_TURN_DEG = 3.0
MAX_PULL_N = 1000.0
RAMP_S = 0.3
HOLD_S = 1.0
START_MOVE_M = 0.002  # the released bag counts as moving once it has slid this far
START_RAMP_N_S = 4.0
# outward directions in the bag's frame (+x out of its front face, +y the robot's right, +z up)
DIRECTIONS = {
    "out": (1.0, 0.0, 0.0),
    "up_out": (1.0, 0.0, 1.0),
    "down_out": (1.0, 0.0, -1.0),
    "right_out": (1.0, 1.0, 0.0),
    "left_out": (1.0, -1.0, 0.0),
}


def handles(world: World) -> dict[str, np.ndarray]:
    """Where a pull takes the bag (bag frame): its handles' centres and its face's centre."""
    m = world.model
    hx = float(m.geom_size[world.geom("ctb_box")][0])
    out = {"face": np.array([hx, 0.0, 0.0])}
    for name, geom in (("front", "ctb_front_handle"), ("side_r", "ctb_side_handle_r"), ("side_l", "ctb_side_handle_l")):
        out[name] = m.geom_pos[world.geom(geom)].copy()
    return out


def _bag_frame(sim: Simulation) -> tuple[np.ndarray, Rotation]:
    b = sim.world.body("ctb")
    sim.sync_kinematics()
    w, x, y, z = sim.data.xquat[b]
    return sim.data.xpos[b].copy(), Rotation.from_quat([x, y, z, w])


def _apply(sim: Simulation, point: np.ndarray, force: np.ndarray) -> None:
    b = sim.world.body("ctb")
    sim.data.xfrc_applied[b, :3] = force
    sim.data.xfrc_applied[b, 3:] = np.cross(point - sim.data.xipos[b], force)


def pull(sim: Simulation, oracle: WorldOracle, point_bag: np.ndarray, direction_bag: np.ndarray, force_n: float,
         hold_s: float = HOLD_S) -> tuple[float, float]:
    """Pull ``force_n`` at a point of the bag along a direction (both bag frame, as the bag sat
    when the pull began), ramped over ``RAMP_S`` then held; (largest move m, largest turn deg)."""
    start = oracle.object_pose("ctb")
    r0 = Rotation.from_quat(np.roll(start.quaternion, -1))
    direction = r0.apply(np.asarray(direction_bag, float) / np.linalg.norm(direction_bag))
    dt = sim.model.opt.timestep
    moved = turned = 0.0
    steps = int((RAMP_S + hold_s) / dt)
    for i in range(steps):
        pos, rot = _bag_frame(sim)
        scale = min(1.0, (i * dt) / RAMP_S)
        _apply(sim, pos + rot.apply(point_bag), scale * force_n * direction)
        sim.step(1, 0.0)
        if i % 10 == 0 or i == steps - 1:
            now = oracle.object_pose("ctb")
            moved = max(moved, float(np.linalg.norm(now.position - start.position)))
            r = Rotation.from_quat(np.roll(now.quaternion, -1))
            turned = max(turned, math.degrees((r0.inv() * r).magnitude()))
    sim.data.xfrc_applied[:] = 0.0
    return moved, turned


def release(sim: Simulation, settle_s: float = 2.0) -> None:
    """Push the button in along its axis hard enough, let the strap wind in."""
    m, d = sim.model, sim.data
    body = m.body("buckle_button").id
    stiffness = float(m.jnt_stiffness[sim.world.joint("buckle_button_slide")])
    for _ in range(int(0.5 / m.opt.timestep)):
        sim.sync_kinematics()
        d.xfrc_applied[body, :3] = 2.0 * stiffness * 0.006 * (d.xmat[body].reshape(3, 3) @ [-1.0, 0.0, 0.0])
        sim.step(1, 0.0)
    d.xfrc_applied[body] = 0.0
    sim.step(int(settle_s / m.opt.timestep), 0.0)


def start_force(sim: Simulation, oracle: WorldOracle, limit_n: float = 60.0) -> float:
    """The outward force at the bag's centre of mass at which it starts sliding (ramped)."""
    start = oracle.object_pose("ctb").position
    _, rot = _bag_frame(sim)
    direction = rot.apply([1.0, 0.0, 0.0])
    dt = sim.model.opt.timestep
    b = sim.world.body("ctb")
    f = 0.0
    while f < limit_n:
        f += START_RAMP_N_S * dt
        sim.data.xfrc_applied[b, :3] = f * direction
        sim.data.xfrc_applied[b, 3:] = 0.0
        sim.step(1, 0.0)
        if float(np.linalg.norm(oracle.object_pose("ctb").position - start)) > START_MOVE_M:
            break
    sim.data.xfrc_applied[:] = 0.0
    return f


def _fresh(world_factory: WorldFactory) -> tuple[Simulation, WorldOracle]:
    sim = Simulation(world_factory())
    sim.step(int(0.5 / sim.model.opt.timestep), 0.0)  # settle
    return sim, WorldOracle(sim)


def _holds(world_factory: WorldFactory, point: np.ndarray, direction: tuple[float, ...], force: float) -> bool:
    sim, oracle = _fresh(world_factory)
    try:
        moved, turned = pull(sim, oracle, point, np.asarray(direction), force)
        return moved < MAX_MOVE_M and turned < MAX_TURN_DEG
    finally:
        sim.close()


@dataclass(frozen=True)
class HoldCase:
    handle: str
    direction: str
    hold_n: float


def latched_cases(world_factory: WorldFactory = build_world, tolerance_n: float = 10.0) -> list[HoldCase]:
    """Per handle and direction: the largest pull held (bisection between 0 and ``MAX_PULL_N``)."""
    sim, _ = _fresh(world_factory)
    points = handles(sim.world)
    sim.close()
    out = []
    for hname, point in points.items():
        for dname, direction in DIRECTIONS.items():
            lo, hi = 0.0, MAX_PULL_N
            if _holds(world_factory, point, direction, hi):
                out.append(HoldCase(hname, dname, hi))
                continue
            while hi - lo > tolerance_n:
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if _holds(world_factory, point, direction, mid) else (lo, mid)
            out.append(HoldCase(hname, dname, lo))
    return out


def released_hold(world_factory: WorldFactory = build_world) -> float:
    """The released restraint's added hold: start force released minus start force free (N)."""
    sim, oracle = _fresh(world_factory)
    release(sim)
    released = start_force(sim, oracle)
    sim.close()
    sim, oracle = _fresh(world_factory)
    _free(sim, oracle)
    free = start_force(sim, oracle)
    sim.close()
    return released - free


def _free(sim: Simulation, oracle: WorldOracle) -> None:
    """No restraint at all: its contact pairs off, the harness wound in."""
    sim.model.pair_gap[:] = 10.0  # a pair's contact counts only within margin - gap: never
    oracle.wind_in_strap()
    sim.step(int(0.5 / sim.model.opt.timestep), 0.0)


def hold_figures(world_factory: WorldFactory = build_world) -> dict[str, float]:
    """``{"latched_hold_n", "released_hold_n"}`` for ``scenarios bench dynamics``."""
    cases = latched_cases(world_factory)
    return {"latched_hold_n": min(c.hold_n for c in cases), "released_hold_n": released_hold(world_factory)}
