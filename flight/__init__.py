"""The flight side: delivery, dispatch and all autonomy, on the robot interface."""

import os

# The flight process renders camera frames offscreen on the CPU, which needs EGL; it must be set
# before mujoco is first imported, whichever flight module imports it first.
os.environ.setdefault("MUJOCO_GL", "egl")
