"""Fast kinematics and dynamics of the robot model with pinocchio: site poses from joint states
(the robot's own FK, for reach checks), Jacobians, and the expected joint torques (RNEA) that
the execution checks compare with the measured efforts."""

from __future__ import annotations

import os
import tempfile

import mujoco
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.robot.interface import JointState, Pose

__all__ = ["Kinematics"]


class Kinematics:
    """Pinocchio model of a robot-only MJCF (one root body, placed first)."""

    def __init__(self, robot_xml: str) -> None:
        fd, path = tempfile.mkstemp(suffix=".xml")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(robot_xml)
            self.model = pin.buildModelFromMJCF(path)
        finally:
            os.unlink(path)
        if self.model.nq == 0:
            raise ValueError("pinocchio loaded no joints: the robot must be the first top-level body")
        self.data = self.model.createData()
        # Pinocchio merges the joints of one body (the carriage's x, y, yaw) into a composite
        # joint, so joint names come from MuJoCo; the coordinate order is the same, checked here.
        mj = mujoco.MjModel.from_xml_string(robot_xml)
        if mj.nq != self.model.nq or mj.nv != self.model.nv or mj.nq != mj.nv:
            raise ValueError(f"model mismatch: MuJoCo nq={mj.nq}, pinocchio nq={self.model.nq}")
        self.joint_names: tuple[str, ...] = tuple(mj.joint(i).name for i in range(mj.njnt))
        self._idx_q = {n: int(mj.jnt_qposadr[i]) for i, n in enumerate(self.joint_names)}
        self._idx_v = {n: int(mj.jnt_dofadr[i]) for i, n in enumerate(self.joint_names)}
        self._check_against(mj)
        self.damping = np.array(mj.dof_damping)

    def _check_against(self, mj: mujoco.MjModel) -> None:
        d = mujoco.MjData(mj)
        rng = np.random.default_rng(0)
        lo, hi = mj.jnt_range[:, 0], mj.jnt_range[:, 1]
        d.qpos[:] = np.where(hi > lo, rng.uniform(lo, hi), rng.uniform(-1, 1, mj.nq))
        mujoco.mj_kinematics(mj, d)
        pin.framesForwardKinematics(self.model, self.data, d.qpos.copy())
        for i in range(mj.nsite):
            fid = self.model.getFrameId(mj.site(i).name)
            if fid < self.model.nframes:
                err = np.linalg.norm(self.data.oMf[fid].translation - d.site_xpos[i])
                if err > 1e-6:
                    raise ValueError(f"pinocchio and MuJoCo disagree on site {mj.site(i).name!r} by {err:.2e} m")

    # -- configuration ------------------------------------------------------------------
    def q_from(self, names: tuple[str, ...], values: np.ndarray) -> np.ndarray:
        """Pinocchio configuration from named joint values (unknown names are ignored)."""
        q = pin.neutral(self.model)
        for n, x in zip(names, values):
            i = self._idx_q.get(n)
            if i is not None:
                q[i] = x
        return q

    def q_of(self, state: JointState) -> np.ndarray:
        return self.q_from(state.names, state.position)

    def v_of(self, state: JointState) -> np.ndarray:
        v = np.zeros(self.model.nv)
        for n, x in zip(state.names, state.velocity):
            i = self._idx_v.get(n)
            if i is not None:
                v[i] = x
        return v

    def v_indices(self, names: tuple[str, ...]) -> np.ndarray:
        return np.array([self._idx_v[n] for n in names], dtype=int)

    # -- kinematics ---------------------------------------------------------------------
    def _frame(self, site: str) -> int:
        fid = self.model.getFrameId(site)
        if fid >= self.model.nframes:
            raise KeyError(f"no frame {site!r} in the pinocchio model")
        return fid

    def site_pose(self, q: np.ndarray, site: str) -> Pose:
        """Site pose in the model's world frame (odom for the robot-only MJCF)."""
        fid = self._frame(site)
        pin.framesForwardKinematics(self.model, self.data, q)
        m = self.data.oMf[fid]
        return pose_from(np.array(m.translation), Rotation.from_matrix(np.array(m.rotation)))

    def jacobian(self, q: np.ndarray, site: str) -> np.ndarray:
        """6 x nv site Jacobian (linear; angular) in world-aligned axes at the site origin."""
        fid = self._frame(site)
        return np.array(
            pin.computeFrameJacobian(self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        )

    # -- dynamics -----------------------------------------------------------------------
    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics: the joint torques that produce ``a`` at (q, v) under gravity;
        pinocchio's RNEA includes the rotor inertia (armature), the joints' viscous damping is
        added here (the servos work against it too)."""
        return np.array(pin.rnea(self.model, self.data, q, v, a)) + self.damping * v

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))
