"""The joint controller a real robot would run: position servos behind limits and an e-stop.

Every actuated joint has a position servo (MuJoCo ``position`` actuators with gravity
compensation on the links and a torque limit, ``forcerange``). The controller clamps every
command to the joint's limits, interpolates trajectories at the control rate, watches the
tracking error, and latches a software e-stop on a fault: the trajectory is aborted, every body
joint holds where it is, hands keep their grip, and further commands are refused until reset.
"""

from __future__ import annotations

import mujoco
import numpy as np

from flight.robot import hands
from flight.robot.interface import HandPreset, JointTrajectory, RobotFault, Side, TrajectoryStatus
from flight.robot.sim import model as robot_model
from flight.robot.sim.physics import Simulation

__all__ = ["CONTROL_DT", "JointController"]

CONTROL_DT = 0.004  # 250 Hz servo loop (2 physics steps)
TRACKING_ABORT = 0.5  # rad or m: a trajectory whose error stays above this is aborted ...
TRACKING_ABORT_TIME = 0.3  # ... for this long (a blocked arm, a collision)
_SIDES: tuple[Side, ...] = ("right", "left")


class JointController:
    """Targets for every actuator, trajectory following, limits and the software e-stop."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        m = sim.model
        self.specs = robot_model.joint_specs()
        self.names: tuple[str, ...] = tuple(self.specs)  # actuator order
        self._act = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_servo") for n in self.names}
        self._qadr = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in self.names}
        self._vadr = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in self.names}
        self.lower = np.array([self.specs[n].lower for n in self.names])
        self.upper = np.array([self.specs[n].upper for n in self.names])
        self.index = {n: i for i, n in enumerate(self.names)}
        self.hand_joints = {side: robot_model.HAND_JOINTS[side] for side in _SIDES}
        self._hand_set = {n for side in _SIDES for n in self.hand_joints[side]}
        self._nominal_force = m.actuator_forcerange.copy()
        self.targets = np.array([sim.data.qpos[self._qadr[n]] for n in self.names])
        self._apply()
        self.estop = False
        self.faults: list[str] = []
        self._traj: JointTrajectory | None = None
        self._traj_idx: np.ndarray | None = None
        self._traj_t0 = 0.0
        self._last_status = TrajectoryStatus(False, 0.0, 0.0)
        self._over_since: float | None = None

    # ------------------------------------------------------------------ readings
    def q(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return np.array([self.sim.data.qpos[self._qadr[n]] for n in names])

    def qd(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return np.array([self.sim.data.qvel[self._vadr[n]] for n in names])

    def effort(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return np.array([self.sim.data.actuator_force[self._act[n]] for n in names])

    # ------------------------------------------------------------------ commands
    def _check_names(self, names: tuple[str, ...]) -> np.ndarray:
        unknown = [n for n in names if n not in self.index]
        if unknown:
            raise ValueError(f"unknown joint(s) {unknown}")
        hand = [n for n in names if n in self._hand_set]
        if hand:
            raise ValueError(f"hand joints {hand} are commanded only through set_hand presets")
        if len(set(names)) != len(names):
            raise ValueError(f"joint names repeat: {names}")
        return np.array([self.index[n] for n in names], dtype=int)

    def _refuse_if_stopped(self) -> None:
        if self.estop:
            raise RobotFault(f"software e-stop latched ({', '.join(self.faults) or 'e-stop'}); reset() first")

    def command_positions(self, names: tuple[str, ...], positions: np.ndarray) -> None:
        idx = self._check_names(tuple(names))
        pos = np.asarray(positions, dtype=float).reshape(-1)
        if pos.shape != (len(idx),) or not np.all(np.isfinite(pos)):
            raise ValueError(f"need {len(idx)} finite positions, got {positions!r}")
        self._refuse_if_stopped()
        self._traj = None
        self._last_status = TrajectoryStatus(False, 1.0, 0.0)
        self.targets[idx] = np.clip(pos, self.lower[idx], self.upper[idx])
        self._apply()

    def start_trajectory(self, traj: JointTrajectory) -> None:
        idx = self._check_names(tuple(traj.joint_names))
        times = np.asarray(traj.times, dtype=float)
        pos = np.asarray(traj.positions, dtype=float)
        if times.ndim != 1 or len(times) < 1 or times[0] != 0.0 or np.any(np.diff(times) <= 0):
            raise ValueError("trajectory times must start at 0 and strictly increase")
        if pos.shape != (len(times), len(idx)) or not np.all(np.isfinite(pos)):
            raise ValueError(f"trajectory positions must be finite, shape ({len(times)}, {len(idx)})")
        self._refuse_if_stopped()
        clamped = np.clip(pos, self.lower[idx], self.upper[idx])
        self._traj = JointTrajectory(tuple(traj.joint_names), times, clamped)
        self._traj_idx = idx
        self._traj_t0 = float(self.sim.data.time)
        self._over_since = None
        self._last_status = TrajectoryStatus(True, 0.0, 0.0)

    def stop(self) -> None:
        """Cancel the trajectory and hold the measured position of every body joint."""
        if self._traj is not None:
            self._last_status = TrajectoryStatus(False, self._last_status.progress, self._last_status.tracking_error,
                                                 "stopped")
        self._traj = None
        self._hold_here()

    def set_hand(self, side: Side, preset: HandPreset, effort: float) -> None:
        if side not in _SIDES:
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        try:
            preset = HandPreset(preset)
        except ValueError:
            raise ValueError(f"unknown hand preset {preset!r}") from None
        if not np.isfinite(effort) or not 0.0 <= effort <= 1.0:
            raise ValueError(f"grip effort must be in 0..1, got {effort}")
        self._refuse_if_stopped()
        scale = max(float(effort), hands.MIN_EFFORT)
        for name, target in hands.preset_targets(preset, self.hand_joints[side]).items():
            i = self.index[name]
            self.targets[i] = float(np.clip(target, self.lower[i], self.upper[i]))
            a = self._act[name]
            self.sim.model.actuator_forcerange[a] = self._nominal_force[a] * scale
        self._apply()

    # ------------------------------------------------------------------ e-stop
    def trip(self, reason: str) -> None:
        if reason not in self.faults:
            self.faults.append(reason)
        if self.estop:
            return
        self.estop = True
        if self._traj is not None:
            self._last_status = TrajectoryStatus(False, self._last_status.progress, self._last_status.tracking_error,
                                                 "estop")
        self._traj = None
        self._hold_here()

    def reset(self, persisting: list[str]) -> None:
        if persisting:
            raise RobotFault(f"cannot reset: fault cause still present ({', '.join(persisting)})")
        self.estop = False
        self.faults.clear()
        self._hold_here()

    def _hold_here(self) -> None:
        for n in self.names:
            if n not in self._hand_set:
                i = self.index[n]
                self.targets[i] = float(np.clip(self.sim.data.qpos[self._qadr[n]], self.lower[i], self.upper[i]))
        self._apply()

    # ------------------------------------------------------------------ servo loop
    def _apply(self) -> None:
        d = self.sim.data
        for n, i in self.index.items():
            d.ctrl[self._act[n]] = self.targets[i]

    def tick(self) -> None:
        """Called once per control period before physics: faults, trajectory interpolation."""
        for reason in self.sim.take_faults():
            self.trip(reason)
        if self._traj is None or self._traj_idx is None:
            return
        traj, idx = self._traj, self._traj_idx
        t = float(self.sim.data.time) - self._traj_t0
        duration = float(traj.times[-1])
        if t >= duration:
            q_cmd = traj.positions[-1]
        else:
            k = int(np.searchsorted(traj.times, t, side="right")) - 1
            s = (t - traj.times[k]) / (traj.times[k + 1] - traj.times[k])
            q_cmd = traj.positions[k] + s * (traj.positions[k + 1] - traj.positions[k])
        self.targets[idx] = q_cmd
        self._apply()
        q = self.q(traj.joint_names)
        err = float(np.max(np.abs(q_cmd - q))) if len(q) else 0.0
        progress = 1.0 if duration <= 0 else min(1.0, t / duration)
        dropped = self.sim.trajectory_fault(progress)
        if dropped:  # the drive let go of the motion: stop and hold, no e-stop
            self._last_status = TrajectoryStatus(False, progress, err, dropped)
            self._traj = None
            self._hold_here()
            return
        if err > TRACKING_ABORT:
            self._over_since = t if self._over_since is None else self._over_since
            if t - self._over_since >= TRACKING_ABORT_TIME:
                self._last_status = TrajectoryStatus(False, progress, err, "tracking_error")
                self._traj = None
                self._hold_here()
                return
        else:
            self._over_since = None
        if t >= duration:
            self._last_status = TrajectoryStatus(False, 1.0, err)
            self._traj = None
        else:
            self._last_status = TrajectoryStatus(True, progress, err)

    @property
    def trajectory_active(self) -> bool:
        return self._traj is not None

    def status(self) -> TrajectoryStatus:
        return self._last_status
