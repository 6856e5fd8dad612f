"""``MujocoRobot``: the robot interface (flight/robot/interface.py) over the MuJoCo world.

It reports only what the robot's own sensors give: joint encoders, carriage odometry (the
carriage joints), camera images with the camera pose from the robot's kinematics, fingertip and
palm touch, wrist force/torque, and its fault state. Time moves only through :meth:`advance`,
paced against the mission clock by :class:`~flight.robot.sim.pacer.Pacer`.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from flight.robot.interface import (
    CameraFrame,
    CameraIntrinsics,
    FaultState,
    HandPreset,
    JointState,
    JointTrajectory,
    Pose,
    Side,
    TrajectoryStatus,
    Wrench,
)
from flight.robot.joints import CARRIAGE_SLIDES
from flight.robot.sim import model as robot_model
from flight.robot.sim.controller import CONTROL_DT, JointController
from flight.robot.sim.pacer import Pacer
from flight.robot.sim.physics import Simulation
from flight.robot.sim.sensing import EncoderNoise
from shared.clock import Clock

__all__ = ["MujocoRobot"]

_OPTICAL_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])  # MuJoCo camera (-z view, +y up) -> OpenCV
_PREFIX = {"right": "r_", "left": "l_"}


def _quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat).reshape(9))
    return q


class MujocoRobot:
    """The simulated R2 behind :class:`flight.robot.interface.RobotInterface`."""

    def __init__(self, sim: Simulation, clock: Clock, *, pacer: Pacer | None = None) -> None:
        self._sim = sim
        self._clock = clock
        self._pacer = pacer if pacer is not None else Pacer(clock)
        self._ctl = JointController(sim)
        m = sim.model
        self._names = robot_model.JOINT_NAMES
        self._steps_per_tick = max(1, int(round(CONTROL_DT / m.opt.timestep)))
        self._tick_dt = self._steps_per_tick * m.opt.timestep
        self._carriage = sim.world.body("carriage")
        self._cam = {c: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, c) for c in robot_model.CAMERAS}
        self._intrinsics = {c: self._camera_intrinsics(i) for c, i in self._cam.items()}
        self._sensor = {}
        for side, p in _PREFIX.items():
            for pad in robot_model.TOUCH_PADS:
                self._sensor[(side, pad)] = self._sensor_slice(f"{p}touch_{pad}")
            self._sensor[(side, "force")] = self._sensor_slice(f"{p}wrist_force")
            self._sensor[(side, "torque")] = self._sensor_slice(f"{p}wrist_torque")
        self._ft_site = {side: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{p}wrist_ft")
                         for side, p in _PREFIX.items()}
        self._hand_body = {side: sim.world.body(f"{p}hand") for side, p in _PREFIX.items()}
        self._encoders = EncoderNoise(sim.world.spec.sensing, self._names, CARRIAGE_SLIDES)
        self._sim_offset = 0.0
        self._debt = 0.0

    def _sensor_slice(self, name: str) -> slice:
        sid = mujoco.mj_name2id(self._sim.model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        adr = int(self._sim.model.sensor_adr[sid])
        return slice(adr, adr + int(self._sim.model.sensor_dim[sid]))

    def _camera_intrinsics(self, cam_id: int) -> CameraIntrinsics:
        w, h = robot_model.CAMERA_WIDTH, robot_model.CAMERA_HEIGHT
        fy = (h / 2) / math.tan(math.radians(float(self._sim.model.cam_fovy[cam_id])) / 2)
        return CameraIntrinsics(w, h, fy, fy, (w - 1) / 2, (h - 1) / 2)

    # ------------------------------------------------------------------ proprioception
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    def joint_state(self) -> JointState:
        c = self._ctl
        q = self._encoders.read(self._names, c.q(self._names))
        return JointState(self._names, q, c.qd(self._names), c.effort(self._names), self.now())

    def base_in_odom(self) -> Pose:
        joints = robot_model.CARRIAGE_JOINTS
        x, y, z, yaw = self._encoders.read(joints, self._ctl.q(joints))
        return Pose(np.array([x, y, z]), np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]))

    # ------------------------------------------------------------------ cameras
    def camera_names(self) -> tuple[str, ...]:
        return robot_model.CAMERAS

    def capture(self, camera: str) -> CameraFrame:
        """Render one head camera now (raises CameraDropout while a dropout fault is active)."""
        if camera not in self._cam:
            raise ValueError(f"unknown camera {camera!r}; cameras: {robot_model.CAMERAS}")
        stamp = self.now()
        image = self._sim.render(camera, stamp)
        d = self._sim.data
        cid = self._cam[camera]
        base_r = d.xmat[self._carriage].reshape(3, 3)
        base_p = d.xpos[self._carriage]
        cam_r = d.cam_xmat[cid].reshape(3, 3) @ _OPTICAL_FROM_MUJOCO
        pose = Pose(base_r.T @ (d.cam_xpos[cid] - base_p), _quat(base_r.T @ cam_r))
        return CameraFrame(camera, image, self._intrinsics[camera], pose, self.base_in_odom(), stamp)

    # ------------------------------------------------------------------ commands
    def command_positions(self, names: tuple[str, ...], positions: np.ndarray) -> None:
        self._ctl.command_positions(tuple(names), positions)

    def start_trajectory(self, trajectory: JointTrajectory) -> None:
        self._ctl.start_trajectory(trajectory)

    def trajectory_status(self) -> TrajectoryStatus:
        return self._ctl.status()

    def stop(self) -> None:
        self._ctl.stop()

    def set_hand(self, side: Side, preset: HandPreset, effort: float = 1.0) -> None:
        self._ctl.set_hand(side, preset, effort)

    def set_arm_stiffness(self, side: Side, stiffness: float) -> None:
        self._ctl.set_arm_stiffness(side, stiffness)

    # ------------------------------------------------------------------ touch and force
    def touch(self, side: Side) -> dict[str, float]:
        self._check_side(side)
        data = self._sim.data.sensordata
        return {pad: float(data[self._sensor[(side, pad)]][0]) for pad in robot_model.TOUCH_PADS}

    def wrist_wrench(self, side: Side) -> Wrench:
        """Force/torque the hand exerts on its environment, in the base frame, hand weight tared."""
        self._check_side(side)
        m, d = self._sim.model, self._sim.data
        site = self._ft_site[side]
        site_r = d.site_xmat[site].reshape(3, 3)
        force_w = site_r @ d.sensordata[self._sensor[(side, "force")]]
        torque_w = site_r @ d.sensordata[self._sensor[(side, "torque")]]
        # tare: the sensor also carries the weight of the hand beyond it (known from the model)
        body = self._hand_body[side]
        mass = float(m.body_subtreemass[body])
        weight = mass * m.opt.gravity
        lever = d.subtree_com[body] - d.site_xpos[site]
        force_w = force_w + weight
        torque_w = torque_w + np.cross(lever, weight)
        base_r = d.xmat[self._carriage].reshape(3, 3)
        return Wrench(base_r.T @ force_w, base_r.T @ torque_w, self.now())

    @staticmethod
    def _check_side(side: str) -> None:
        if side not in _PREFIX:
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")

    # ------------------------------------------------------------------ faults
    def fault_state(self) -> FaultState:
        for reason in self._sim.take_faults():
            self._ctl.trip(reason)
        return FaultState(self._ctl.estop, tuple(self._ctl.faults))

    def trigger_estop(self, reason: str = "operator e-stop") -> None:
        """The software e-stop button (operator or supervisor)."""
        self._ctl.trip(reason)

    def reset(self) -> None:
        self._ctl.reset(self._sim.persisting_causes(self.now()))

    # ------------------------------------------------------------------ the harness's, across a restart
    def latched(self) -> dict[str, Any]:
        """What the robot's own controller keeps if the flight software dies (see the sim host)."""
        return self._ctl.latched()

    def relatch(self, latched: dict[str, Any]) -> None:
        self._ctl.relatch(latched)

    def hold_for(self, dt: float, t0: float) -> None:
        """``dt`` s of physics from mission time ``t0`` with the robot holding where it is, the
        mission clock left alone: the world going on while the flight software was down."""
        for i in range(int(dt / self._tick_dt)):
            self._ctl.tick()
            self._sim.step(self._steps_per_tick, t0 + i * self._tick_dt)
        self._ctl.check_faults()

    # ------------------------------------------------------------------ time
    def now(self) -> float:
        return self._clock.now()

    def advance(self, dt: float) -> None:
        """Let ``dt`` s pass: servo ticks of CONTROL_DT, paced against the clock."""
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"advance needs a finite dt >= 0, got {dt}")
        t0 = self._clock.now()
        self._sim_offset = 0.0

        def step(h: float) -> None:
            # whole servo ticks; the remainder carries over to the next call
            self._debt += h
            n = int(math.floor(self._debt / self._tick_dt + 1e-9))
            self._debt -= n * self._tick_dt
            for _ in range(n):
                self._ctl.tick()
                self._sim.step(self._steps_per_tick, t0 + self._sim_offset)
                self._sim_offset += self._tick_dt

        self._pacer.run(dt, step, idle_after=not self._ctl.trajectory_active)
        self._ctl.check_faults()  # faults raised in the last step trip now, not at the next call
