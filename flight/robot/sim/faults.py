"""Faults the scenario harness injects, each a dataclass with its parameters and a seed.

A fault is a hook the simulation calls at fixed points (see physics.Simulation):
``on_build(world)`` edits the compiled model, ``on_tick(sim, t)`` runs after physics steps,
``persisting_cause(t)`` blocks a reset, ``before_capture``/``perturb_scene``/``after_capture``
act on camera frames. Every effect is physical or visual, so the autonomy meets it the way a
real robot would: through its sensors. A fault's fields carry the names its parameters have in
the fault catalogue (``fault_catalogue.py``), the scenario files and ``--fault``. Only the
harness side (``scenarios/``, the sim host) and tests import this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from flight.robot.interface import CameraDropout

if TYPE_CHECKING:  # the hooks' arguments; kept out of the import so the fault catalogue loads without MuJoCo
    from flight.robot.sim.physics import Simulation
    from flight.robot.sim.world import World

__all__ = [
    "BagFriction",
    "BuckleStiff",
    "CameraDropoutFault",
    "DriveDropout",
    "JointFault",
    "MarkerDisplaced",
    "MarkerNoise",
]


@dataclass
class MarkerDisplaced:
    """A marker printed/stuck away from where the object dictionary says (the paper's help
    case: the restraint marker a little low). ``offset_m`` is in the object's frame; when None it
    is drawn from ``low_range`` metres straight down, with ``seed``."""

    marker_id: int
    offset_m: tuple[float, float, float] | None = None
    low_range: tuple[float, float] = (0.01, 0.03)
    rot_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # extra tilt of the marker, extrinsic xyz
    seed: int = 0

    def resolved_offset(self) -> np.ndarray:
        if self.offset_m is not None:
            return np.asarray(self.offset_m, float)
        lo, hi = self.low_range
        return np.array([0.0, 0.0, -float(np.random.default_rng(self.seed).uniform(lo, hi))])

    def on_build(self, world: World) -> None:
        if self.marker_id not in world.marker_geom:
            raise ValueError(f"MarkerDisplaced: no marker {self.marker_id} in the world")
        g = world.marker_geom[self.marker_id]
        m = world.model
        m.geom_pos[g] += self.resolved_offset()
        if any(self.rot_deg):
            w, x, y, z = m.geom_quat[g]
            rot = Rotation.from_euler("xyz", self.rot_deg, degrees=True) * Rotation.from_quat([x, y, z, w])
            qx, qy, qz, qw = rot.as_quat()
            m.geom_quat[g] = [qw, qx, qy, qz]


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(0.0, 1.0, 3)
    return v / np.linalg.norm(v)


@dataclass
class MarkerNoise:
    """Per-frame jitter of the printed markers' rendered poses, and now and then an errant one
    (a large jump), as a detector on a real camera sees: small pose noise and outliers."""

    std_m: float = 0.002  # position, per axis
    std_deg: float = 1.0  # rotation, per axis
    share: float = 0.05  # of marker frames that are errant
    errant_offset: float = 0.06  # m
    errant_rot_deg: float = 20.0
    marker_ids: tuple[int, ...] | None = None  # None: all
    seed: int = 0
    # one stream per marker (seed, id): a marker printed elsewhere in the world leaves the others' draws alone
    _rngs: dict[int, np.random.Generator] = field(init=False, repr=False, default_factory=dict)

    def perturb_scene(self, sim: Simulation, camera: str, t: float) -> None:
        d = sim.data
        for mid, g in sim.world.marker_geom.items():
            if self.marker_ids is not None and mid not in self.marker_ids:
                continue
            rng = self._rngs.setdefault(mid, np.random.default_rng([self.seed, mid]))
            errant = rng.random() < self.share
            dp = rng.normal(0.0, self.std_m, 3)
            rv = np.radians(rng.normal(0.0, self.std_deg, 3))
            if errant:
                dp += rng.normal(0.0, 1.0, 3) / np.sqrt(3) * self.errant_offset
                rv += np.radians(self.errant_rot_deg) * _unit(rng)
            r = d.geom_xmat[g].reshape(3, 3)
            # keep the tilted plate in front of the surface it is printed on, or it hides
            lift = float(sim.model.geom_size[g][0]) * np.sin(min(np.linalg.norm(rv), 0.5)) + 0.001
            normal = r[:, 2]
            dp = dp - (dp @ normal) * normal + max(dp @ normal, 0.0) * normal + lift * normal
            d.geom_xmat[g] = (Rotation.from_rotvec(rv).as_matrix() @ r).reshape(9)
            d.geom_xpos[g] += dp



@dataclass
class BuckleStiff:
    """The buckle's button needs ``force_n`` to release instead of the world's own force (a stiff
    or dirty buckle)."""

    force_n: float = 30.0
    seed: int = 0

    def on_build(self, world: World) -> None:
        if self.force_n <= 0:
            raise ValueError(f"BuckleStiff.force_n must be > 0, got {self.force_n}")
        factor = self.force_n / world.spec.restraint.buckle_force_n
        world.model.jnt_stiffness[world.joint("buckle_button_slide")] *= factor


@dataclass
class BagFriction:
    """More friction between the bag and the shelf (a snagged or heavier-packed bag)."""

    mu: float = 0.9
    seed: int = 0

    def on_build(self, world: World) -> None:
        m = world.model
        bag = world.body("ctb")
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == bag and m.geom_contype[g]:
                m.geom_friction[g][0] = self.mu


@dataclass
class JointFault:
    """A joint reports a fault ``at_s`` after mission time ``since`` (the mission's start); the
    software e-stop trips. The cause persists for ``persist_for`` s (a reset before then is
    refused)."""

    joint: str = "r_joint3"
    at_s: float = 0.0
    persist_for: float = 0.0
    since: float = 0.0
    seed: int = 0
    fired: bool = field(default=False, init=False)

    @property
    def at_time(self) -> float:
        """The mission time it fires."""
        return self.since + self.at_s

    def on_tick(self, sim: Simulation, t: float) -> None:
        if not self.fired and t >= self.at_time:
            self.fired = True
            sim.report_fault(f"joint_fault:{self.joint}")

    def persisting_cause(self, t: float) -> str | None:
        if self.fired and t < self.at_time + self.persist_for:
            return f"joint_fault:{self.joint}"
        return None


@dataclass
class DriveDropout:
    """The next ``count`` trajectories are dropped part-way (at ``at_progress``) by a drive that
    faults out and recovers at once: the controller stops the motion and holds, no e-stop. The
    autonomy sees it as the controller's abort reason, as it would on a real robot."""

    count: int = 1
    at_progress: float = 0.4
    joint: str = "r_joint2"
    seed: int = 0
    fired: int = field(default=0, init=False)

    def on_trajectory(self, progress: float) -> str | None:
        if self.fired < self.count and progress >= self.at_progress:
            self.fired += 1
            return f"drive_fault:{self.joint}"
        return None


@dataclass
class CameraDropoutFault:
    """Cameras deliver nothing for ``duration_s`` from ``start_s`` after mission time ``since``
    (the mission's start)."""

    start_s: float = 0.0
    duration_s: float = 1.0
    cameras: tuple[str, ...] | None = None  # None: all
    since: float = 0.0
    seed: int = 0

    def before_capture(self, sim: Simulation, camera: str, t: float) -> None:
        start = self.since + self.start_s
        end = start + self.duration_s
        if start <= t < end and (self.cameras is None or camera in self.cameras):
            raise CameraDropout(f"camera {camera} dropout until t={end:.3f}")
