"""A small robot-only MJCF with the contract's names (carriage, waist, one right arm with
r_palm/r_point sites) and a one-box map, for unit tests that must not depend on the world."""

from __future__ import annotations

FIXTURE_ARM = ("r_joint0", "r_joint1", "r_joint2", "r_joint3", "r_joint4", "r_wrist_pitch", "r_wrist_yaw")


def fixture_mjcf() -> str:
    return """
<mujoco model="fixture_arm">
  <compiler angle="radian"/>
  <default><geom contype="1" conaffinity="1" density="500"/></default>
  <worldbody>
    <body name="carriage" pos="0 0 0">
      <joint name="carriage_x" type="slide" axis="1 0 0" range="-3 3"/>
      <joint name="carriage_y" type="slide" axis="0 1 0" range="-3 3"/>
      <joint name="carriage_yaw" type="hinge" axis="0 0 1" range="-3.14 3.14"/>
      <geom name="carriage_box" type="box" size="0.2 0.2 0.3" pos="0 0 0.3"/>
      <body name="torso" pos="0 0 0.7">
        <joint name="waist" axis="0 0 1" range="-3 3"/>
        <geom name="torso_box" type="box" size="0.1 0.15 0.2" pos="0 0 0.2"/>
        <body name="r_shoulder" pos="0 -0.22 0.35">
          <joint name="r_joint0" axis="0 1 0" range="-3.1 3.1"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <body name="r_upper" pos="0 -0.05 0">
            <joint name="r_joint1" axis="1 0 0" range="-3.1 3.1"/>
            <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
            <body name="r_upper2" pos="0 0 0">
              <joint name="r_joint2" axis="0 0 1" range="-3.1 3.1"/>
              <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
              <geom name="r_upper_geom" type="capsule" fromto="0 0 -0.02 0 0 -0.26" size="0.045"/>
              <body name="r_fore" pos="0 0 -0.33">
                <joint name="r_joint3" axis="0 1 0" range="-3.1 3.1"/>
                <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
                <body name="r_fore2" pos="0 0 0">
                  <joint name="r_joint4" axis="0 0 1" range="-3.1 3.1"/>
                  <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
                  <geom name="r_fore_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.25" size="0.04"/>
                  <body name="r_wrist" pos="0 0 -0.31">
                    <joint name="r_wrist_pitch" axis="0 1 0" range="-3.1 3.1"/>
                    <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
                    <body name="r_hand" pos="0 0 0">
                      <joint name="r_wrist_yaw" axis="1 0 0" range="-3.1 3.1"/>
                      <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
                      <site name="r_wrist_ft" pos="0 0 0"/>
                      <geom name="r_hand_geom" type="box" size="0.015 0.04 0.05" pos="0 0 -0.06"/>
                      <site name="r_palm" pos="0.02 0 -0.06" quat="0.7071068 0 0.7071068 0"/>
                      <site name="r_point" pos="0 0 -0.14" quat="0 1 0 0"/>
                      <geom name="r_index_geom" type="capsule" fromto="0 0 -0.1 0 0 -0.13" size="0.008"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


FIXTURE_MAP = {
    "boxes": [
        {"name": "wall", "size": [0.05, 0.6, 0.5], "position": [0.75, -0.2, 0.9], "rpy_deg": [0, 0, 0]},
    ]
}
