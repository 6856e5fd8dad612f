"""Test-only scripting from ground truth: a damped-least-squares IK on the sim's own model.

Autonomy never does this (it plans with its own models from perceived poses); the tests use it to
script presses and grasps at the *true* object positions.
"""

from __future__ import annotations

import mujoco
import numpy as np

from flight.robot.sim import model as robot_model


def site_pose(m: mujoco.MjModel, d: mujoco.MjData, site: str) -> tuple[np.ndarray, np.ndarray]:
    sid = m.site(site).id
    return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()


def solve_ik(m: mujoco.MjModel, qpos: np.ndarray, site: str, joints: tuple[str, ...], target_pos: np.ndarray,
             target_axes: dict[int, np.ndarray], *, iters: int = 300, posture: np.ndarray | None = None,
             tol: float = 1e-4) -> tuple[np.ndarray, float, float]:
    """Joint values of ``joints`` that put ``site`` at ``target_pos`` with its local axis ``k``
    along ``target_axes[k]`` (world). Returns (q of joints, position error m, axis error rad)."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    jid = [m.joint(j).id for j in joints]
    qadr = np.array([m.jnt_qposadr[j] for j in jid])
    dadr = np.array([m.jnt_dofadr[j] for j in jid])
    lo = np.array([m.jnt_range[j][0] for j in jid])
    hi = np.array([m.jnt_range[j][1] for j in jid])
    sid = m.site(site).id
    jacp = np.zeros((3, m.nv))
    jacr = np.zeros((3, m.nv))
    q0 = d.qpos[qadr].copy() if posture is None else posture
    perr = aerr = np.inf
    for _ in range(iters):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        p = d.site_xpos[sid]
        r = d.site_xmat[sid].reshape(3, 3)
        e_p = target_pos - p
        e_r = np.zeros(3)
        for k, axis in target_axes.items():
            e_r += np.cross(r[:, k], axis / np.linalg.norm(axis))
        perr, aerr = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
        if perr < tol and aerr < 1e-3:
            break
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        jac = np.vstack([jacp[:, dadr], 0.3 * jacr[:, dadr]])
        err = np.concatenate([e_p, 0.3 * e_r])
        lam = 1e-3
        jjt = jac @ jac.T + lam * np.eye(6)
        dq = jac.T @ np.linalg.solve(jjt, err)
        # a gentle pull towards the posture in the null space keeps the elbow sensible
        null = np.eye(len(jid)) - np.linalg.pinv(jac) @ jac
        dq += null @ (0.05 * (q0 - d.qpos[qadr]))
        d.qpos[qadr] = np.clip(d.qpos[qadr] + np.clip(dq, -0.2, 0.2), lo, hi)
    return d.qpos[qadr].copy(), perr, aerr


def arm_joints(side: str = "right") -> tuple[str, ...]:
    return robot_model.ARM_JOINTS[side]
