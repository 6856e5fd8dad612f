"""The joint controller a real robot would run: rate-limited position servos with gravity
feed-forward, torque limits, variable arm stiffness, and an e-stop.

Every actuated joint has a position servo (a MuJoCo ``position`` actuator). Commands set a
*goal* (clamped to the joint's range); each servo tick the *setpoint* the servo tracks moves
towards it no faster than the joint's speed limit allows (the robot description's command
speed), whatever was commanded: a trajectory, a jump, a hand preset. The links carry their own
weight; the controller adds the model's gravity torque at the encoders' configuration
(pinocchio) as a feed-forward and shifts each servo's torque range by it, so servo plus
feed-forward stays within the drive's torque limit. The arms' servo stiffness can be lowered
for contact (impedance: a soft arm gives way to what it touches). The tracking error is the
setpoint's, so a command the rate limit slows is no tracking error. A fault latches a software
e-stop: the trajectory is aborted, every body joint holds where it is, hands keep their grip,
and further commands are refused until reset.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from flight.robot import hands
from flight.robot.description import COMMAND_FRACTION
from flight.robot.interface import HandPreset, JointTrajectory, RobotFault, Side, TrajectoryStatus
from flight.robot.sim import model as robot_model
from flight.robot.sim.gravity import GravityModel
from flight.robot.sim.physics import Simulation

__all__ = ["CONTROL_DT", "MIN_STIFFNESS", "JointController"]

CONTROL_DT = 0.004  # 250 Hz servo loop (2 physics steps)
TRACKING_ABORT = 0.5  # rad or m: a trajectory whose error stays above this is aborted ...
TRACKING_ABORT_TIME = 0.3  # ... for this long (a blocked arm, a collision)
RAMP_S = 0.1  # a setpoint reaches its full speed (and stops from it) in this long
MIN_STIFFNESS = 0.05  # of the nominal servo stiffness: softer and the arm would not hold a pose
_SIDES: tuple[Side, ...] = ("right", "left")


class JointController:
    """Goals and setpoints for every actuator, trajectory following, limits and the e-stop."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        m = sim.model
        self.specs = robot_model.joint_specs()
        self.names: tuple[str, ...] = tuple(self.specs)  # actuator order
        self.index = {n: i for i, n in enumerate(self.names)}
        self._act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_servo") for n in self.names])
        self._qadr = np.array([int(m.jnt_qposadr[m.joint(n).id]) for n in self.names])
        self._vadr = np.array([int(m.jnt_dofadr[m.joint(n).id]) for n in self.names])
        self.lower = np.array([self.specs[n].lower for n in self.names])
        self.upper = np.array([self.specs[n].upper for n in self.names])
        self._vmax = np.array([COMMAND_FRACTION * self.specs[n].speed for n in self.names])
        self._amax = self._vmax / RAMP_S
        self._rate = np.zeros(len(self.names))  # the setpoints' velocity
        self._torque = np.array([self.specs[n].force for n in self.names])
        self.force = self._torque.copy()  # the torque limit in force (a hand's scaled by its grip effort)
        self.hand_joints = {side: robot_model.HAND_JOINTS[side] for side in _SIDES}
        self._hand_set = {n for side in _SIDES for n in self.hand_joints[side]}
        self._body = np.array([n not in self._hand_set for n in self.names])
        self._kp = m.actuator_gainprm[self._act, 0].copy()
        self._kv = -m.actuator_biasprm[self._act, 2].copy()
        self._gravity = GravityModel(self.names)
        self._robot_q = np.array([int(m.jnt_qposadr[m.joint(n).id]) for n in self._gravity.names])
        self.feedforward = np.zeros(len(self.names))
        self.goal = np.clip(sim.data.qpos[self._qadr], self.lower, self.upper)
        self.setpoint = self.goal.copy()
        self.estop = False
        self.faults: list[str] = []
        self._traj: JointTrajectory | None = None
        self._traj_idx: np.ndarray | None = None
        self._traj_t0 = 0.0
        self._last_status = TrajectoryStatus(False, 0.0, 0.0)
        self._over_since: float | None = None
        self._apply()

    # ------------------------------------------------------------------ readings
    def _ids(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return np.array([self.index[n] for n in names], dtype=int)

    def q(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return self.sim.data.qpos[self._qadr[self._ids(names)]].copy()

    def qd(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        return self.sim.data.qvel[self._vadr[self._ids(names)]].copy()

    def effort(self, names: tuple[str, ...] | list[str]) -> np.ndarray:
        """The drive's torque: servo plus gravity feed-forward (what a joint torque sensor reads)."""
        i = self._ids(names)
        return self.sim.data.actuator_force[self._act[i]] + self.feedforward[i]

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
        self.goal[idx] = np.clip(pos, self.lower[idx], self.upper[idx])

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
            self.goal[i] = float(np.clip(target, self.lower[i], self.upper[i]))
            self.force[i] = self._torque[i] * scale

    def set_arm_stiffness(self, side: Side, stiffness: float) -> None:
        """Scale one arm's servo stiffness (damping follows, at the same damping ratio)."""
        if side not in _SIDES:
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        if not math.isfinite(stiffness) or not MIN_STIFFNESS <= stiffness <= 1.0:
            raise ValueError(f"arm stiffness must be in {MIN_STIFFNESS}..1 of the nominal, got {stiffness}")
        self._refuse_if_stopped()
        self._stiffen(side, stiffness)

    def _stiffen(self, side: Side, stiffness: float) -> None:
        i = self._ids(robot_model.ARM_JOINTS[side])
        a = self._act[i]
        m = self.sim.model
        m.actuator_gainprm[a, 0] = self._kp[i] * stiffness
        m.actuator_biasprm[a, 1] = -self._kp[i] * stiffness
        m.actuator_biasprm[a, 2] = -self._kv[i] * math.sqrt(stiffness)

    def arm_stiffness(self, side: Side) -> float:
        """One arm's servo stiffness as a share of its nominal."""
        i = self._ids(robot_model.ARM_JOINTS[side])[0]
        return float(self.sim.model.actuator_gainprm[self._act[i], 0] / self._kp[i])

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

    # ------------------------------------------------------------------ outliving the flight software
    def latched(self) -> dict[str, Any]:
        """What this controller keeps when the flight software above it dies: each hand's grip
        (goals, setpoints, torque limits), each arm's stiffness (a soft arm in contact stays
        soft) and the e-stop latch with its faults. A trajectory does not outlive it (nothing
        streams it any more): body joints hold where they are."""
        hand = ~self._body
        return {"hand_goal": self.goal[hand].tolist(), "hand_setpoint": self.setpoint[hand].tolist(),
                "hand_force": self.force[hand].tolist(),
                "arm_stiffness": {side: self.arm_stiffness(side) for side in _SIDES},
                "estop": self.estop, "faults": list(self.faults)}

    def relatch(self, latched: dict[str, Any]) -> None:
        """Take up what :meth:`latched` gave (a restarted flight process over the same robot)."""
        hand = ~self._body
        for key in ("hand_goal", "hand_setpoint", "hand_force"):
            if len(latched[key]) != int(hand.sum()):
                raise ValueError(f"{key}: {len(latched[key])} hand joints saved, this robot has {int(hand.sum())}")
        self.goal[hand] = latched["hand_goal"]
        self.setpoint[hand] = latched["hand_setpoint"]
        self.force[hand] = latched["hand_force"]
        for side in _SIDES:
            stiffness = float(latched["arm_stiffness"][side])
            if not math.isfinite(stiffness) or not MIN_STIFFNESS <= stiffness <= 1.0:
                raise ValueError(f"arm_stiffness.{side}: {stiffness} is not in {MIN_STIFFNESS}..1")
            self._stiffen(side, stiffness)
        self.estop, self.faults = bool(latched["estop"]), [str(f) for f in latched["faults"]]
        self._traj = None
        self._hold_here()

    def _hold_here(self) -> None:
        """Goal and setpoint of every body joint where it is now (hands keep theirs)."""
        here = np.clip(self.sim.data.qpos[self._qadr], self.lower, self.upper)
        self.goal[self._body] = here[self._body]
        self.setpoint[self._body] = here[self._body]
        self._rate[self._body] = 0.0
        self._apply()

    # ------------------------------------------------------------------ servo loop
    def _apply(self) -> None:
        """Setpoints to the servos; gravity feed-forward at the encoders' configuration, within
        the torque limit, and the servos' torque range shifted by it."""
        m, d = self.sim.model, self.sim.data
        d.ctrl[self._act] = self.setpoint
        ff = np.clip(self._gravity.torques(d.qpos[self._robot_q]), -self.force, self.force)
        self.feedforward = ff
        d.qfrc_applied[self._vadr] = ff
        m.actuator_forcerange[self._act, 0] = -self.force - ff
        m.actuator_forcerange[self._act, 1] = self.force - ff

    def check_faults(self) -> None:
        """Trip on faults the simulation reported since the last look."""
        for reason in self.sim.take_faults():
            self.trip(reason)

    def tick(self) -> None:
        """Once per control period before physics: faults, the trajectory's goal, the setpoints
        rate-limited towards the goals, the servos updated, the tracking watched."""
        self.check_faults()
        t = float(self.sim.data.time) - self._traj_t0
        if self._traj is not None and self._traj_idx is not None:
            traj = self._traj
            if t >= float(traj.times[-1]):
                self.goal[self._traj_idx] = traj.positions[-1]
            else:
                k = int(np.searchsorted(traj.times, t, side="right")) - 1
                s = (t - traj.times[k]) / (traj.times[k + 1] - traj.times[k])
                self.goal[self._traj_idx] = traj.positions[k] + s * (traj.positions[k + 1] - traj.positions[k])
        self._rate_limit()
        self._apply()
        if self._traj is not None and self._traj_idx is not None:
            self._watch(t)

    def _rate_limit(self) -> None:
        """Move each setpoint towards its goal: at most the command speed, speeding up and
        slowing down within ``RAMP_S`` of it (so the servo follows without overshoot), and
        slow enough to stop at the goal."""
        gap = self.goal - self.setpoint
        dist = np.abs(gap)
        want = np.sign(gap) * np.minimum.reduce([self._vmax, np.sqrt(2 * self._amax * dist), dist / CONTROL_DT])
        dv = self._amax * CONTROL_DT
        self._rate = np.clip(want, self._rate - dv, self._rate + dv)
        self.setpoint = self.setpoint + self._rate * CONTROL_DT
        there = (np.abs(self.goal - self.setpoint) < 1e-9) | ((dist <= np.abs(self._rate) * CONTROL_DT) & (np.abs(self._rate) <= dv))
        self.setpoint[there] = self.goal[there]
        self._rate[there] = 0.0

    def _watch(self, t: float) -> None:
        """The running trajectory's status: progress, tracking error (of the setpoint), aborts."""
        assert self._traj is not None and self._traj_idx is not None
        idx = self._traj_idx
        duration = float(self._traj.times[-1])
        q = self.sim.data.qpos[self._qadr[idx]]
        err = float(np.max(np.abs(self.setpoint[idx] - q))) if len(idx) else 0.0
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
        arrived = bool(np.array_equal(self.setpoint[idx], self.goal[idx]))
        if t >= duration and arrived:
            self._last_status = TrajectoryStatus(False, 1.0, err)
            self._traj = None
        else:
            self._last_status = TrajectoryStatus(True, progress, err)

    @property
    def trajectory_active(self) -> bool:
        return self._traj is not None

    def status(self) -> TrajectoryStatus:
        return self._last_status
