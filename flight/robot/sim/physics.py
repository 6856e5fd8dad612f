"""The simulation core: MjData, physics steps, the buckle latch, rendering, and fault hooks.

This is the *world*, not the robot's view of it: the robot interface (robot.py) reads only the
robot's own sensors from it, and the oracle reads ground truth from it. Faults are hooks that
the simulation calls at fixed points (``on_tick``, ``before_capture``, ``after_capture``);
they report robot faults through :meth:`Simulation.report_fault`.
"""

from __future__ import annotations

import os

# The cameras render in software (Mesa's llvmpipe) where there is no GPU. Its default of one
# thread per core only contends with the flight's own work on a small machine: one render
# thread took 10 ms of CPU and 21 ms of wall per 640x480 frame, against 12 and 45 ms with its
# threads, with a sweep beside it. Set before the first GL context; a caller's value is kept.
os.environ.setdefault("LP_NUM_THREADS", "1")

import mujoco  # noqa: E402  (after the renderer's setting)
import numpy as np  # noqa: E402

from flight.robot.sim import model as robot_model
from flight.robot.sim.restraint import RELEASE_TRAVEL
from flight.robot.sim.world import World, build_world

__all__ = ["Simulation"]


class Simulation:
    """One world's physics state. Time here is physics time (``data.time``)."""

    def __init__(self, world: World | None = None) -> None:
        self.world = world if world is not None else build_world()
        self.model = self.world.model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key("home").id)
        mujoco.mj_forward(self.model, self.data)
        self._button_adr = self.model.jnt_qposadr[self.world.joint("buckle_button_slide")]
        self._latch = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, "restraint_latch")
        self.released_at: float | None = None
        self._pending_faults: list[str] = []
        self._renderer: mujoco.Renderer | None = None

    @property
    def hooks(self) -> list:
        return self.world.hooks

    @property
    def latched(self) -> bool:
        return bool(self.data.eq_active[self._latch])

    def button_travel(self) -> float:
        return float(self.data.qpos[self._button_adr])

    def step(self, nstep: int, mission_time: float) -> None:
        """Advance physics ``nstep`` steps, then run the latch and the fault hooks."""
        mujoco.mj_step(self.model, self.data, nstep=nstep)
        if self.released_at is None and self.button_travel() >= RELEASE_TRAVEL:
            self.data.eq_active[self._latch] = 0
            self.released_at = float(self.data.time)
        for hook in self.hooks:
            if hasattr(hook, "on_tick"):
                hook.on_tick(self, mission_time)

    def sync_kinematics(self) -> None:
        """Body, geom, site and camera poses for the current qpos (mj_step leaves them one step old)."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    # ------------------------------------------------------------------ faults
    def report_fault(self, reason: str) -> None:
        """A fault hook tells the robot's controller that something tripped (it e-stops)."""
        self._pending_faults.append(reason)

    def take_faults(self) -> list[str]:
        out, self._pending_faults = self._pending_faults, []
        return out

    def trajectory_fault(self, progress: float) -> str | None:
        """Why a hook drops the running trajectory now (a drive that faults out), if one does."""
        for hook in self.hooks:
            if hasattr(hook, "on_trajectory"):
                reason = hook.on_trajectory(progress)
                if reason:
                    return reason
        return None

    def persisting_causes(self, mission_time: float) -> list[str]:
        """Fault causes that are still present (a reset cannot clear them yet)."""
        out = []
        for hook in self.hooks:
            if hasattr(hook, "persisting_cause"):
                cause = hook.persisting_cause(mission_time)
                if cause:
                    out.append(cause)
        return out

    # ------------------------------------------------------------------ rendering
    def render(self, camera: str, mission_time: float) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of one camera; fault hooks may refuse or perturb it."""
        for hook in self.hooks:
            if hasattr(hook, "before_capture"):
                hook.before_capture(self, camera, mission_time)
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, robot_model.CAMERA_HEIGHT, robot_model.CAMERA_WIDTH)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self.sync_kinematics()
        try:
            for hook in self.hooks:
                if hasattr(hook, "perturb_scene"):
                    hook.perturb_scene(self, camera, mission_time)
            self._renderer.update_scene(self.data, camera=camera)
            image = self._renderer.render().copy()
        finally:
            # a perturbed scene must not leak into physics or the oracle: recompute poses
            self.sync_kinematics()
        for hook in self.hooks:
            if hasattr(hook, "after_capture"):
                image = hook.after_capture(self, camera, mission_time, image)
        return image

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
