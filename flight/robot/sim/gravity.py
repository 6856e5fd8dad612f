"""Gravity torques of the robot's own links from its model (pinocchio), as R2's controller
computes them: the joints carry their weight, the drives hold it with a feed-forward torque
from the encoders, and the position servos only correct what is left."""

from __future__ import annotations

import functools
import os
import tempfile

import mujoco
import numpy as np
import pinocchio as pin

from flight.robot.sim.model import robot_mjcf

__all__ = ["GravityModel"]


@functools.cache
def _robot() -> tuple[pin.Model, tuple[str, ...]]:
    """The robot-only model, and its joint names in pinocchio's coordinate order (MuJoCo's)."""
    xml = robot_mjcf()
    fd, path = tempfile.mkstemp(suffix=".xml")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(xml)
        model = pin.buildModelFromMJCF(path)
    finally:
        os.unlink(path)
    mj = mujoco.MjModel.from_xml_string(xml)
    if mj.nq != model.nq or mj.nv != model.nv or mj.nq != mj.njnt:
        raise ValueError(f"pinocchio and MuJoCo disagree on the robot: nq {model.nq} vs {mj.nq}")
    return model, tuple(mj.joint(i).name for i in range(mj.njnt))


class GravityModel:
    """``torques(q)``: the gravity torque of each of ``joints`` at the robot's configuration
    ``q`` (every robot joint, in :attr:`names` order)."""

    def __init__(self, joints: tuple[str, ...]) -> None:
        self._model, self.names = _robot()
        self._data = self._model.createData()
        index = {n: i for i, n in enumerate(self.names)}
        missing = [n for n in joints if n not in index]
        if missing:
            raise ValueError(f"joints {missing} are not in the robot model")
        self._out = np.array([index[n] for n in joints], dtype=int)

    def torques(self, q: np.ndarray) -> np.ndarray:
        tau = pin.computeGeneralizedGravity(self._model, self._data, np.asarray(q, dtype=float))
        return np.asarray(tau)[self._out]
