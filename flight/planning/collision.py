"""Validity of robot configurations against the planning world (robot, map, scene).

Only pairs whose relative pose the planned joints can change are judged: an arm link against
the rack, against a template, or against another part of the robot that does not move with
it. Environment contacts count when closer than a clearance (the safety margin); robot self
contacts when they penetrate by more than ``SELF_SLACK``. Contacts with allowed objects (the object a Cartesian motion
is meant to touch) are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from flight.planning.trajectory import resample
from flight.planning.world import PlanningWorld

__all__ = ["Contact", "CollisionChecker", "group_body_masks", "group_geom_masks", "excluded_body_pairs", "SELF_SLACK"]

# Robot self contacts count only past this penetration: the model's link primitives overlap by a
# few millimetres near the joints (the forearm capsule and the wrist flange) where the real
# links do not.
SELF_SLACK = 0.005


def group_body_masks(model: mujoco.MjModel, group: tuple[str, ...]) -> np.ndarray:
    """Per body, a bit mask of the group joints that move it (0: the group cannot move it)."""
    index = {model.joint(n).id: i for i, n in enumerate(group)}
    body_mask = np.zeros(model.nbody, dtype=np.int64)
    for b in range(1, model.nbody):
        mask = body_mask[model.body_parentid[b]]
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            if j in index:
                mask |= 1 << index[j]
        body_mask[b] = mask
    return body_mask


def group_geom_masks(model: mujoco.MjModel, group: tuple[str, ...]) -> np.ndarray:
    """Per geom, a bit mask of the group joints that move it (0: the group cannot move it).
    Two geoms with equal masks keep their relative pose whatever the group does."""
    return group_body_masks(model, group)[model.geom_bodyid]


def excluded_body_pairs(model: mujoco.MjModel) -> set[tuple[int, int]]:
    """Body id pairs of the model's contact exclusions."""
    sig = model.exclude_signature
    return {(int(s >> 16), int(s & 0xFFFF)) for s in sig[: model.nexclude]}


@dataclass(frozen=True)
class Contact:
    geom1: str
    geom2: str
    distance: float  # m, negative = penetration

    def __str__(self) -> str:
        return f"{self.geom1} / {self.geom2} at {self.distance * 1000:.1f} mm"


class CollisionChecker:
    """Checks configurations of one joint group; create one per planning request (it copies
    the world's current scene and baseline joints)."""

    def __init__(
        self,
        world: PlanningWorld,
        group: tuple[str, ...],
        *,
        clearance: float = 0.01,
        allowed_objects: tuple[str, ...] = (),
    ) -> None:
        if clearance > world.margin:
            raise ValueError(f"clearance {clearance} exceeds the world's contact margin {world.margin}")
        self.world = world
        self.model = world.model
        self.data = mujoco.MjData(self.model)
        self.data.mocap_pos[:] = world.data.mocap_pos
        self.data.mocap_quat[:] = world.data.mocap_quat
        self.baseline = world.qpos.copy()
        self.group = group
        self.qadr = world.joint_qadr(group)
        self.clearance = clearance
        self.body_mask = group_body_masks(self.model, group)
        self.geom_mask = self.body_mask[self.model.geom_bodyid]
        self.env = ~world.robot_geom
        allowed = np.zeros(self.model.ngeom, dtype=bool)
        for obj in allowed_objects:
            allowed[world.object_geoms(obj)] = True
        self.allowed = allowed
        self.checks = 0

    def _collide(self, q: np.ndarray) -> None:
        d = self.data
        d.qpos[:] = self.baseline
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        self.checks += 1

    def _bad(self, clearance: float) -> np.ndarray:
        n = self.data.ncon
        if n == 0:
            return np.zeros(0, dtype=int)
        g = self.data.contact.geom[:n]
        dist = self.data.contact.dist[:n]
        g1, g2 = g[:, 0], g[:, 1]
        relevant = self.geom_mask[g1] != self.geom_mask[g2]
        relevant &= ~(self.allowed[g1] | self.allowed[g2])
        env_pair = self.env[g1] | self.env[g2]
        too_close = np.where(env_pair, dist < clearance, dist < -SELF_SLACK)
        return np.nonzero(relevant & too_close)[0]

    def valid(self, q: np.ndarray, clearance: float | None = None) -> bool:
        self._collide(q)
        return len(self._bad(self.clearance if clearance is None else clearance)) == 0

    def contacts(self, q: np.ndarray, clearance: float | None = None) -> list[Contact]:
        """The offending contacts at ``q`` (for the operator-readable failure detail)."""
        self._collide(q)
        out = []
        for i in self._bad(self.clearance if clearance is None else clearance):
            c = self.data.contact[int(i)]
            names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(x)) or f"geom{x}" for x in c.geom]
            out.append(Contact(names[0], names[1], float(c.dist)))
        return out

    def site_bound(self, q: np.ndarray, site: str) -> bool:
        """Whether every offending contact at ``q`` is between a part that moves rigidly with
        ``site`` (the hand, for a hand's site) and one the group does not move (the rack, a
        template, the torso): then the site's pose alone is in collision, and no other arm
        posture reaching that pose clears it."""
        self._collide(q)
        bad = self._bad(self.clearance)
        if len(bad) == 0:
            return False
        body = int(self.model.site_bodyid[self.model.site(site).id])
        rigid = self.geom_mask == self.body_mask[body]
        g = self.data.contact.geom[bad]
        still = self.geom_mask == 0
        return bool(np.all((rigid[g[:, 0]] & still[g[:, 1]]) | (rigid[g[:, 1]] & still[g[:, 0]])))

    def check_path(self, path: np.ndarray, *, max_step: float, clearance: float) -> tuple[bool, np.ndarray | None]:
        """Dense re-check: every ``max_step`` (rad) along the piecewise-linear path. Returns
        (ok, first bad configuration)."""
        for q in resample(np.atleast_2d(path), max_step):
            if not self.valid(q, clearance):
                return False, q
        return True, None
