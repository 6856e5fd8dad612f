# Cargo Transfer Bag (single), 0.25 deep x 0.50 wide x 0.42 high. Object frame: origin at the
# bag's centre, +x out of the front face (towards the robot), +z up, +y = z x x.
# Handles (ops/objects.yaml): front bar along y at (0.170, 0, 0.12), r 0.012, 33 mm clear of the
# face; side bars along x at (0, +-0.290, 0.12), r 0.012.
#
# Palm frame (docs/contracts.md): +z out of the palm (n), +x along the fingers (f). The grasp is
# a hook from below and behind: the palm faces the bag and down at 45 deg (n = (-1, 0, -1)/sqrt2),
# the open fingers point up and in (f = (-1, 0, 1)/sqrt2) and lie 20 mm behind the bar on its
# upper side, with the bar 75 mm out along the fingers; closing curls them over the bar into the
# gap behind it, so pulling hooks the bar. (A palm square to the face needs 90 deg of wrist
# bend; R2's wrist pitch stops at 46.) palm = bar - 0.02 n - 0.075 f; pregrasp = palm - 0.08 n.
name: ctb
description: Cargo Transfer Bag with a front handle and two side handles
collision:
  - {name: body, shape: box, extents: [0.25, 0.50, 0.42]}
  - {name: front_handle, shape: cylinder, radius: 0.012, length: 0.15, position: [0.170, 0, 0.12], rpy_deg: [90, 0, 0]}
  - {name: side_handle_pos, shape: cylinder, radius: 0.012, length: 0.15, position: [0, 0.29, 0.12], rpy_deg: [0, 90, 0]}
  - {name: side_handle_neg, shape: cylinder, radius: 0.012, length: 0.15, position: [0, -0.29, 0.12], rpy_deg: [0, 90, 0]}
waypoint_sets:
  front_handle_right:
    description: right hand hooks the front handle from the front and pulls the bag out
    waypoints:
      - name: pregrasp
        site: r_palm
        position: [0.2938, 0, 0.1377]
        rpy_deg: [180, -45, 180]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: r_palm
        position: [0.2372, 0, 0.0811]
        rpy_deg: [180, -45, 180]
        hand: open
        on_arrival: power
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: r_palm
        position: [0.5872, 0, 0.0811]
        rpy_deg: [180, -45, 180]
        hand: power
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  front_handle_left:
    description: left hand hooks the front handle from the front and pulls the bag out
    waypoints:
      - name: pregrasp
        site: l_palm
        position: [0.2938, 0, 0.1377]
        rpy_deg: [180, -45, 180]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: l_palm
        position: [0.2372, 0, 0.0811]
        rpy_deg: [180, -45, 180]
        hand: open
        on_arrival: power
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: l_palm
        position: [0.5872, 0, 0.0811]
        rpy_deg: [180, -45, 180]
        hand: power
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  side_handle_right:
    description: >-
      right hand hooks the handle on the bag's +y side (the robot's right), the same hook turned
      to that side; reachable once the bag is partly out of the rack
    waypoints:
      - name: pregrasp
        site: r_palm
        position: [0.0, 0.4136, 0.1377]
        rpy_deg: [180, -45, -90]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: r_palm
        position: [0.0, 0.357, 0.0811]
        rpy_deg: [180, -45, -90]
        hand: open
        on_arrival: power
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: r_palm
        position: [0.30, 0.357, 0.0811]
        rpy_deg: [180, -45, -90]
        hand: power
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
