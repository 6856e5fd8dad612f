"""The MuJoCo implementation of the robot interface, and its world."""

import os

# Offscreen rendering on the CPU needs EGL (Mesa llvmpipe); it must be set before mujoco loads.
os.environ.setdefault("MUJOCO_GL", "egl")
