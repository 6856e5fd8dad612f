# Known static structure in odom (the frame where the carriage stands at zero carriage joints).
# The planner's validity checker uses these boxes; the simulator builds its rack from this file.
# Box `size` is the full edge lengths (m); `pose.rpy_deg` is extrinsic x-y-z (scipy "xyz").
frame: odom
boxes:
  - {name: rack_left_wall,   size: [0.86, 0.03, 2.0],  pose: {position: [2.28, 0.51, 1.0],   rpy_deg: [0, 0, 0]}}
  - {name: rack_right_wall,  size: [0.86, 0.03, 2.0],  pose: {position: [2.28, -0.51, 1.0],  rpy_deg: [0, 0, 0]}}
  - {name: rack_back,        size: [0.02, 0.99, 2.0],  pose: {position: [2.70, 0.0, 1.0],    rpy_deg: [0, 0, 0]}}
  - {name: rack_shelf,       size: [0.86, 0.99, 0.03], pose: {position: [2.28, 0.0, 0.985],  rpy_deg: [0, 0, 0]}}
  - {name: rack_upper_shelf, size: [0.86, 0.99, 0.03], pose: {position: [2.28, 0.0, 1.815],  rpy_deg: [0, 0, 0]}}
  - {name: rack_top,         size: [0.86, 0.99, 0.02], pose: {position: [2.28, 0.0, 1.99],   rpy_deg: [0, 0, 0]}}
  - {name: rack_lower_panel, size: [0.02, 0.99, 0.97], pose: {position: [1.86, 0.0, 0.485],  rpy_deg: [0, 0, 0]}}
  # restraint hardware fixed to the rack: the strap's hinge block and the buckle's catch
  - {name: strap_anchor,     size: [0.024, 0.04, 0.06], pose: {position: [2.042, 0.325, 1.11], rpy_deg: [0, 0, 0]}}
  - {name: buckle_catch,     size: [0.03, 0.036, 0.09], pose: {position: [2.031, -0.27, 1.125], rpy_deg: [0, 0, 0]}}
