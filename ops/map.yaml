# Known static structure in odom (the frame where the carriage stands at zero carriage joints).
# The planner's validity checker uses these boxes; the simulator builds its racks from this file at
# these poses plus the world's drawn offsets (flight/robot/sim/world_spec.py: the racks as built).
# Box `size` is the full edge lengths (m); `pose.rpy_deg` is extrinsic x-y-z (scipy "xyz").
frame: odom
# Where each rack stands (shared/rack_map.py): every rack is built to the layout below (its
# `boxes` and `slots`), written where rack1 stands; a rack's copy is the layout turned `yaw_deg`
# about the odom origin's vertical, then moved by `position`. rack1's slots keep the layout's
# names (lower-middle); rack2's are rack2-lower-middle and so on, its boxes rack2/<box>. rack2
# stands to the robot's right as it faces rack1, its bays open towards +y: its front (y -2.45)
# is 2.3 m from where the robot carries a bag clear of rack1, and it holds no rack1 box's place.
racks:
  rack1: {position: [0.0, 0.0], yaw_deg: 0}
  rack2: {position: [-0.3, -0.6], yaw_deg: -90}
boxes:
  # two shelves of three bays (0.84 m inner width, 0.03 m dividers; bay centres y = +0.87, 0, -0.87)
  - {name: rack_left_wall,   size: [0.86, 0.03, 2.3],  pose: {position: [2.28, 1.305, 1.15],  rpy_deg: [0, 0, 0]}}
  - {name: rack_right_wall,  size: [0.86, 0.03, 2.3],  pose: {position: [2.28, -1.305, 1.15], rpy_deg: [0, 0, 0]}}
  - {name: rack_left_divider,  size: [0.86, 0.03, 1.29], pose: {position: [2.28, 0.435, 1.645],  rpy_deg: [0, 0, 0]}}
  - {name: rack_right_divider, size: [0.86, 0.03, 1.29], pose: {position: [2.28, -0.435, 1.645], rpy_deg: [0, 0, 0]}}
  - {name: rack_back,        size: [0.02, 2.64, 2.3],  pose: {position: [2.70, 0.0, 1.15],    rpy_deg: [0, 0, 0]}}
  # the lower shelf runs 0.15 m out of the rack as a ledge, so a bag drawn out stays supported
  - {name: rack_shelf,       size: [1.01, 2.64, 0.03], pose: {position: [2.205, 0.0, 0.985], rpy_deg: [0, 0, 0]}}
  - {name: rack_upper_shelf, size: [0.86, 2.64, 0.03], pose: {position: [2.28, 0.0, 1.815],  rpy_deg: [0, 0, 0]}}
  # the upper bays are 0.46 m high (1.83 to 2.29): a single CTB with its front handle is 0.452 m
  - {name: rack_top,         size: [0.86, 2.64, 0.01], pose: {position: [2.28, 0.0, 2.295],  rpy_deg: [0, 0, 0]}}
  - {name: rack_lower_panel, size: [0.02, 2.64, 0.97], pose: {position: [1.86, 0.0, 0.485],  rpy_deg: [0, 0, 0]}}

# Standing poses for the mission's joint moves (joint values in rad / m). At rack_front the
# bag's front face is 0.70 m in front of the shoulders, both CTB markers and the buckle marker
# are in both head cameras' views, and the right hand reaches the buckle button (POINT preset,
# pushing along +x odom) and the CTB's top-edge front handle (palm down, fingers forward) within R2's
# limits (checked by tests/robot/test_reachability.py). Every station stands on the floor
# (carriage_z 0): the standing places by an object lift the carriage for one above the arms'
# reach (flight/task_library/standing.py, remove-ctb on the upper shelf).
stations:
  start:
    joints: {carriage_x: 0.0, carriage_y: 0.0, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: 0.0, neck_1: 0.0, neck_2: 0.0}
  rack_front:
    joints: {carriage_x: 1.35, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: -0.262, neck_1: -0.305, neck_2: -0.262}
    arms:
      right_ready: {r_joint0: -0.435, r_joint1: -0.16, r_joint2: -1.278, r_joint3: -2.224,
                    r_joint4: 1.878, r_wrist_pitch: 0.13, r_wrist_yaw: -0.261}
      # the left arm hangs at the side, out of the cameras' view and 0.1 m clear of the body
      left_ready: {l_joint0: -0.9, l_joint1: 0.2, l_joint2: -1.0, l_joint3: -1.6,
                   l_joint4: 1.5708, l_wrist_pitch: 0.0, l_wrist_yaw: 0.0}
  # looking into an upper slot (its shelf at 1.83 m) from the place in front of it: the head
  # tilted up as far as the neck goes
  rack_look_upper:
    joints: {carriage_x: 1.35, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: 0.17, neck_1: -0.305, neck_2: 0.17}
  # the pull: the carriage backs 0.45 m with the hand closed on the CTB's front handle (the arm
  # holds its grasp posture, so no arm joints here); the bag comes ~0.35 m out onto the ledge
  pull_out:
    joints: {carriage_x: 0.90, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: -0.262, neck_1: -0.305, neck_2: -0.262}
  carry_clear:
    joints: {carriage_x: 0.55, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: -0.262, neck_1: -0.305, neck_2: -0.262}
  # carrying a bag to another rack and looking for its labels (0.72 m over its lower shelf, on
  # the middle bay's dividers): the head level, over the held bag's top
  carry_look_labels:
    joints: {carriage_x: 0.55, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: 0.0, neck_1: -0.305, neck_2: 0.0}
  # standing back from a slot after a stow (the base placed by the slot): the arms go back to
  # their ready postures out of the bay, before the robot steps up to look at what it stowed
  stow_back:
    joints: {carriage_x: 0.85, carriage_y: 0.25, carriage_z: 0.0, carriage_yaw: 0.0, waist: 0.0,
             neck_0: -0.262, neck_1: -0.305, neck_2: -0.262}
    arms:
      right_ready: {r_joint0: -0.435, r_joint1: -0.16, r_joint2: -1.278, r_joint3: -2.224,
                    r_joint4: 1.878, r_wrist_pitch: 0.13, r_wrist_yaw: -0.261}
      left_ready: {l_joint0: -0.9, l_joint1: 0.2, l_joint2: -1.0, l_joint3: -1.6,
                   l_joint4: 1.5708, l_wrist_pitch: 0.0, l_wrist_yaw: 0.0}

# The layout's slots: each bay's open front, centred, on its shelf's top; +x out of the rack (the
# way a bag in it faces). The robot stands and looks by them first (flight/slots.py); what it
# works on is what it sees there.
slots:
  lower-left:   {position: [1.85, 0.87, 1.0], yaw_deg: 180}
  lower-middle: {position: [1.85, 0.0, 1.0], yaw_deg: 180}
  lower-right:  {position: [1.85, -0.87, 1.0], yaw_deg: 180}
  upper-left:   {position: [1.85, 0.87, 1.83], yaw_deg: 180}
  upper-middle: {position: [1.85, 0.0, 1.83], yaw_deg: 180}
  upper-right:  {position: [1.85, -0.87, 1.83], yaw_deg: 180}
