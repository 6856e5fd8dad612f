"""The MuJoCo implementation of the robot interface, and its world (MUJOCO_GL: see flight/__init__)."""
