"""The planner's own world: a MuJoCo model made of the robot-only MJCF, the static structure of
the map file, and the template instances of the planning scene as mocap bodies.

Never the simulator's model: this world knows only what the robot knows (its body, the map,
what perception placed). Template instances move by setting mocap poses; the model is rebuilt
only when the set of instances changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from flight.geometry import pose_from_rpy_deg
from flight.affordance.scene import PlanningScene
from flight.robot.interface import JointState, Pose
from shared.rack_map import MAP_FILE, load_rack_map

__all__ = ["MapBox", "load_map", "PlanningWorld", "ENV_PREFIX_MAP", "ENV_PREFIX_SCENE"]

ENV_PREFIX_MAP = "map/"
ENV_PREFIX_SCENE = "scene/"
_ALL = (1 << 31) - 1  # collide with every robot geom that collides with anything


@dataclass(frozen=True)
class MapBox:
    name: str
    half_size: np.ndarray  # (3,)
    pose: Pose  # odom


def load_map(path: str | Path = MAP_FILE) -> list[MapBox]:
    """The ``boxes`` of the map file (:mod:`shared.rack_map`), as the planner holds them."""
    return [MapBox(b.name, np.asarray(b.size) / 2, pose_from_rpy_deg(np.asarray(b.position), list(b.rpy_deg)))
            for b in load_rack_map(path).boxes]


class PlanningWorld:
    """Robot + map + scene, in odom. ``sync()`` before planning picks up scene changes."""

    def __init__(self, robot_xml: str, map_boxes: list[MapBox], scene: PlanningScene, *, margin: float = 0.01) -> None:
        self.robot_xml = robot_xml
        self.map_boxes = list(map_boxes)
        self.scene = scene
        self.margin = margin  # geom margin of the environment: contacts are reported this early
        self._scene_version = -1
        self._objects: tuple[tuple[str, str], ...] | None = None
        self._always_touching: list[tuple[str, str]] | None = None
        self.model_version = 0  # bumped on every rebuild (users re-create their solvers)
        self.qpos = np.zeros(0)
        self.sync()

    # -- building -----------------------------------------------------------------------
    def _robot_spec(self) -> mujoco.MjSpec:
        """The robot with self-collision switched on (the simulator may leave it off, the
        planner must not), minus the body pairs that overlap by construction."""
        spec = mujoco.MjSpec.from_string(self.robot_xml)
        for g in spec.geoms:
            if g.contype:
                g.conaffinity |= g.contype
        if self._always_touching is None:
            self._always_touching = _always_touching_pairs(spec.compile())
        for a, b in self._always_touching:
            ex = spec.add_exclude()
            ex.bodyname1, ex.bodyname2 = a, b
        return spec

    def _spec(self, objects: tuple[tuple[str, str], ...]) -> mujoco.MjSpec:
        spec = self._robot_spec()
        world = spec.worldbody
        for box in self.map_boxes:
            world.add_geom(
                name=ENV_PREFIX_MAP + box.name,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=box.half_size,
                pos=box.pose.position,
                quat=box.pose.quaternion,
                contype=_ALL,
                conaffinity=_ALL,
                margin=self.margin,
            )
        kinds = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
        for obj, template_name in objects:
            template = self.scene.library.get(template_name)
            body = world.add_body(name=ENV_PREFIX_SCENE + obj, mocap=True)
            for shape in template.collision:
                size = list(shape.size) + [0.0] * (3 - len(shape.size))
                body.add_geom(
                    name=f"{ENV_PREFIX_SCENE}{obj}/{shape.name}",
                    type=kinds[shape.kind],
                    size=size,
                    pos=shape.pose.position,
                    quat=shape.pose.quaternion,
                    contype=_ALL,
                    conaffinity=_ALL,
                    margin=self.margin,
                )
        return spec

    def _build(self, objects: tuple[tuple[str, str], ...]) -> None:
        model = self._spec(objects).compile()
        old = self.qpos
        self.model = model
        self.data = mujoco.MjData(model)
        self.qpos = self.data.qpos.copy()
        if old.shape == self.qpos.shape:
            self.qpos[:] = old
        self._objects = objects
        self.model_version += 1
        self.robot_geom = np.array([not self.is_env_geom(g) for g in range(model.ngeom)])

    def is_env_geom(self, geom: int) -> bool:
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom) or ""
        return name.startswith(ENV_PREFIX_MAP) or name.startswith(ENV_PREFIX_SCENE)

    def sync(self) -> None:
        """Follow the planning scene: rebuild on a new instance set, else move mocap bodies."""
        if self._scene_version == self.scene.version and self._objects is not None:
            return
        version = self.scene.version
        instances = self.scene.instances()
        objects = tuple(sorted((k, v.template.name) for k, v in instances.items()))
        if objects != self._objects:
            self._build(objects)
        for obj, inst in instances.items():
            mocap = self.model.body(ENV_PREFIX_SCENE + obj).mocapid[0]
            pose = inst.pose
            self.data.mocap_pos[mocap] = pose.position
            self.data.mocap_quat[mocap] = pose.quaternion
        self._scene_version = version

    def frozen_model(self, group: tuple[str, ...]) -> mujoco.MjModel:
        """This world with every joint outside ``group`` removed and its current value (the
        baseline ``qpos``) baked into the body poses: a small model for fast IK (nv = the
        group). Valid while the baseline outside the group stays as it is."""
        assert self._objects is not None
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.qpos
        mujoco.mj_kinematics(self.model, data)
        spec = self._spec(self._objects)
        for act in list(spec.actuators):
            spec.delete(act)
        for sensor in list(spec.sensors):
            spec.delete(sensor)
        keep = set(group)
        m = self.model
        for b in range(1, m.nbody):
            first, n = m.body_jntadr[b], m.body_jntnum[b]
            names = [m.joint(j).name for j in range(first, first + n)]
            if not names or any(j in keep for j in names):
                if names and not all(j in keep for j in names):
                    raise ValueError(f"body {m.body(b).name!r} mixes planned and frozen joints {names}")
                continue
            parent = m.body_parentid[b]
            rel = _relative(data.xpos[parent], data.xquat[parent], data.xpos[b], data.xquat[b])
            body = spec.body(m.body(b).name)
            for name in names:
                spec.delete(spec.joint(name))
            body.pos, body.quat = rel
        return spec.compile()

    # -- state --------------------------------------------------------------------------
    def joint_qadr(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in names], dtype=int)

    def set_state(self, state: JointState) -> None:
        """The robot's current joints (carriage, waist, hands...) become the planning baseline."""
        for n, x in zip(state.names, state.position):
            try:
                jid = self.model.joint(n).id
            except KeyError:
                continue
            self.qpos[self.model.jnt_qposadr[jid]] = x

    def set_joints(self, values: dict[str, float]) -> None:
        """Override baseline joints by name (e.g. a hand shaped by its preset)."""
        for n, x in values.items():
            self.qpos[self.model.jnt_qposadr[self.model.joint(n).id]] = x

    def object_geoms(self, obj: str) -> np.ndarray:
        """Geom ids of one scene instance (for allowed contacts)."""
        prefix = f"{ENV_PREFIX_SCENE}{obj}/"
        return np.array(
            [g for g in range(self.model.ngeom) if (mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith(prefix)],
            dtype=int,
        )

    def joint_limits(self, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        ids = [self.model.joint(n).id for n in names]
        rng = self.model.jnt_range[ids]
        return rng[:, 0].copy(), rng[:, 1].copy()


def _always_touching_pairs(model: mujoco.MjModel, samples: int = 300, share: float = 0.9) -> list[tuple[str, str]]:
    """Body pairs whose contacts say nothing about a plan: a body and its grandparent (R2-like
    joints stack at one point, so the shoulder cylinder meets the upper arm, the upper arm the
    forearm), and pairs in contact in at least ``share`` of random configurations (structural
    overlaps such as the thumb's base in the palm)."""
    pairs = {
        (model.body(b).name, model.body(model.body_parentid[model.body_parentid[b]]).name)
        for b in range(1, model.nbody)
        if model.body_parentid[b] > 0 and model.body_parentid[model.body_parentid[b]] > 0
    }
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    counts: dict[tuple[int, int], int] = {}
    for _ in range(samples):
        data.qpos[:] = rng.uniform(lo, hi)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        seen = set()
        for i in range(data.ncon):
            c = data.contact[i]
            if c.dist < 0:
                b = sorted((int(model.geom_bodyid[c.geom[0]]), int(model.geom_bodyid[c.geom[1]])))
                seen.add((b[0], b[1]))
        for pair in seen:
            counts[pair] = counts.get(pair, 0) + 1
    pairs |= {(model.body(a).name, model.body(b).name) for (a, b), n in counts.items() if n >= share * samples}
    return sorted(pairs)


def _relative(p_pos: np.ndarray, p_quat: np.ndarray, c_pos: np.ndarray, c_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Child pose in its parent's frame, from both world poses (MuJoCo quaternions)."""
    inv = np.empty(4)
    mujoco.mju_negQuat(inv, p_quat)
    pos = np.empty(3)
    mujoco.mju_rotVecQuat(pos, c_pos - p_pos, inv)
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, inv, c_quat)
    return pos, quat
