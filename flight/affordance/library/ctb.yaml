# Cargo Transfer Bag (single), 0.25 deep x 0.50 wide x 0.42 high. Object frame: origin at the
# bag's centre, +x out of the front face (towards the robot), +z up, +y = z x x.
# Handles (flight world): the front bar lies along y on the face's top edge, axis at
# (0.170, 0, 0.23), r 0.012 (0.045 in front of the face, 0.02 above the top); side bars along x
# at (0, +-0.290, 0.12), r 0.012.
#
# Palm frame (docs/contracts.md): +z out of the palm (n), +x along the fingers (f).
# Front handle: a hook over the bar. Palm down (n = -z), fingers forward over the bag's top
# (f = -x), turned 10 deg about z (the right hand's wrist would be near its ulnar limit with the
# fingers straight ahead; -10 for the left). The finger bases sit just in front of the bar
# (palm centre x 0.255, 8.5 cm out from the bar's axis) and the straight fingers 5 mm above its
# top (palm at z 0.2415): closing, the first links fold down onto the bar and the second ones
# down behind it, into the 33 mm gap to the face, the tips under it. With the finger bases over
# or behind the bar (the scripted grasp's palm, 2 cm behind it) the fingers sweep down onto the
# bag's top and the pre-curled ring finger wedges there: a squeeze that tips the bag over when
# it is pulled. Measured in the whole mission: the hook holds with the estimate off +-5 mm in
# x/y/z and +-2 deg, and with the palm anywhere in x 0.245..0.265, z 0.2365..0.2465 under the
# +-5 mm errors. Full grip effort: the hook squeezes only the bar; a softer one closes less far (at 0.3
# the fingertips do not reach it; 0.4 and 0.7 passed the same trials).
# The approach comes straight down from 8 cm above. The mission draws the bag out with a carriage
# move, the hand closed (the `pull` waypoint is for an arm-only pull).
# Front handle from below (a bag deep in an upper bay: the rack's top is 8 mm over the bar, no room
# for the hook from above): an underhand hook of the index. Palm up and towards the robot, the
# fingers pointing into the bay and 55 deg up (rpy (0, -55, 180): f = (-0.57, 0, 0.82), n =
# (0.82, 0, 0.57)); the POINT preset keeps the index straight (0.097 long from its base, 0.045
# past the palm centre along f) and curls the other fingers into the palm, clear of the bar. The
# index passes under the bar's front into the 33 mm gap between the bar's back (x 0.158) and the
# face (x 0.125): its tip at (0.142, 0, 0.2315), 8.5 mm clear of the face, 10 mm under the rack's
# top (palm = tip - 0.142 f + 0.014 n); the straight finger passes 1.6 mm under the bar's front. Closing at effort 0.6
# curls it over the bar's back; the carriage then draws the bag out (the `pull` waypoint's wrench
# bounds that). Measured in the simulator (the bag in upper-middle): a 4.9 kg bag at friction 0.26
# came 12 cm out, a 1.8 kg one at 0.15 16 cm; pulled by its top the bag tips forward about its
# front edge until its back corner meets the rack's top (~11 deg), and a 15 kg bag at 0.4 wedges
# there (4 cm, 144 N) and the finger slips. The approach is straight along f from 6 cm back.
# Front face, pushed (a bag let go near the bay's front lies too far out): the right index
# (POINT preset, the point frame's +z along the push) touches the face's middle 5 cm over the
# template frame (a single CTB's face 0.26 m over its shelf, a half CTB's 0.08: the template
# frame sits by the handle, 0.21 and 0.03 m over the shelf) and the carriage pushes the bag
# along the bay, the arm held, bounded by `push`'s wrench (up to a 15 kg bag's friction on the
# shelf, ~60 N): pushed lower than 0.125 m / friction (0.31 m at 0.4) a box slides, it does
# not tip. The touch stops 1 cm short of the face. A face a few centimetres over the shelf leaves
# no room under the hand and the wrist for the level push: the `_from_above` set pushes the same
# point from 30 deg above (rpy [180, 60, 0]).
# Both hands on the front handle (a bag over one arm's payload): the bar between its posts is
# 0.14 m long and a hand 0.086 m wide, so each hand hooks with its index and middle only (the
# HOOK preset: ring and little folded clear of the posts, the thumb under the palm), the palms
# 0.058 m either side of the bar's middle (the indexes 0.031 m from it, the middles 0.049), each
# turned the way its single hook is, by 6 deg (not 10: the turned fingertips converge on the
# other hand's). The robot stands square in front of the bag. Both hands reach their grasp poses open,
# then close together at half effort: closed at full effort the two hooks squeeze the bar up into
# the palms, lift the bag's front and tip it (15 deg) until the fingers slip off the bar.
# Side handle: a hook from below: the palm faces the bag and down at 45 deg (n), the open fingers
# point up and in (f), 20 mm off the bar, the bar 75 mm out along them: palm = bar - 0.02 n -
# 0.075 f; pregrasp = palm - 0.08 n.
name: ctb
description: Cargo Transfer Bag with a front handle and two side handles
collision:
  - {name: body, shape: box, extents: [0.25, 0.50, 0.42]}
  - {name: front_handle, shape: cylinder, radius: 0.012, length: 0.15, position: [0.170, 0, 0.23], rpy_deg: [90, 0, 0]}
  - {name: side_handle_pos, shape: cylinder, radius: 0.012, length: 0.15, position: [0, 0.29, 0.12], rpy_deg: [0, 90, 0]}
  - {name: side_handle_neg, shape: cylinder, radius: 0.012, length: 0.15, position: [0, -0.29, 0.12], rpy_deg: [0, 90, 0]}
waypoint_sets:
  front_handle_right:
    description: right hand wraps the front handle from above and pulls the bag out
    waypoints:
      - name: pregrasp
        site: r_palm
        position: [0.255, 0, 0.3215]
        rpy_deg: [0, 180, 10]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: r_palm
        position: [0.255, 0, 0.2415]
        rpy_deg: [0, 180, 10]
        hand: open
        on_arrival: power
        effort: 1.0
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: r_palm
        position: [0.310, 0, 0.2425]
        rpy_deg: [0, 180, 10]
        hand: power
        effort: 1.0
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  stow_front_handle_right:
    description: >-
      right hand, hooked on the front handle, carries the bag into a bay: the carriage moves of
      the stow are bounded by `carry` (the bag hanging in the hook: the heaviest bag's 147 N swinging)
    waypoints:
      - name: carry
        site: r_palm
        position: [0.255, 0, 0.2415]
        rpy_deg: [0, 180, 10]
        hand: power
        effort: 1.0
        motion: lift
        tolerance: {position: 0.08, angle_deg: 15}
        wrench: {force_max: 300}
  under_front_handle_right:
    description: >-
      right hand hooks the front handle from below with the index (palm up, the index up behind
      the bar) to draw a bag out from under a low shelf, then lets go
    waypoints:
      - name: pregrasp
        site: r_palm
        position: [0.2693, 0, 0.0741]
        rpy_deg: [0, -55, 180]
        hand: point
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: r_palm
        position: [0.2349, 0, 0.1232]
        rpy_deg: [0, -55, 180]
        hand: point
        on_arrival: power
        effort: 0.6
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
      - name: pull
        site: r_palm
        position: [0.2949, 0, 0.1232]
        rpy_deg: [0, -55, 180]
        hand: power
        effort: 0.6
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 100}
  front_handle_left:
    description: left hand wraps the front handle from above and pulls the bag out
    waypoints:
      - name: pregrasp
        site: l_palm
        position: [0.255, 0, 0.3215]
        rpy_deg: [0, 180, -10]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: l_palm
        position: [0.255, 0, 0.2415]
        rpy_deg: [0, 180, -10]
        hand: open
        on_arrival: power
        effort: 1.0
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: l_palm
        position: [0.310, 0, 0.2425]
        rpy_deg: [0, 180, -10]
        hand: power
        effort: 1.0
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  push_face_right:
    description: >-
      right index touches the bag's front face for the carriage to push the bag along the bay
    waypoints:
      - name: prepush
        site: r_point
        position: [0.20, 0, 0.05]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: touch
        site: r_point
        position: [0.135, 0, 0.05]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
      - name: push
        site: r_point
        position: [0.125, 0, 0.05]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  push_face_right_from_above:
    description: >-
      right index touches the bag's front face for the carriage to push the bag along the bay
    waypoints:
      - name: prepush
        site: r_point
        position: [0.191, 0, 0.0825]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: touch
        site: r_point
        position: [0.135, 0, 0.05]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
      - name: push
        site: r_point
        position: [0.125, 0, 0.05]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
  pair_front_handle_right:
    description: >-
      right hand of the two hooked side by side on the front handle (a bag over one arm's
      payload): reached open, closed with the other hand
    waypoints:
      - name: pregrasp
        site: r_palm
        position: [0.255, 0.058, 0.3215]
        rpy_deg: [0, 180, 6]
        hand: hook
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: r_palm
        position: [0.255, 0.058, 0.2415]
        rpy_deg: [0, 180, 6]
        hand: hook
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
  pair_front_handle_left:
    description: >-
      left hand of the two hooked side by side on the front handle (a bag over one arm's
      payload): reached open, closed with the other hand
    waypoints:
      - name: pregrasp
        site: l_palm
        position: [0.255, -0.058, 0.3215]
        rpy_deg: [0, 180, -6]
        hand: hook
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: l_palm
        position: [0.255, -0.058, 0.2415]
        rpy_deg: [0, 180, -6]
        hand: hook
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
  side_handle_left:
    description: >-
      left hand hooks the handle on the bag's -y side (the robot's left), the same hook turned to
      that side (the paper's second hand on the second handle); reachable once the bag is partly
      out of the rack
    waypoints:
      - name: pregrasp
        site: l_palm
        position: [0.0, -0.4138, 0.1377]
        rpy_deg: [180, -45, 90]
        hand: open
        motion: free
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: grasp
        site: l_palm
        position: [0.0, -0.3572, 0.0811]
        rpy_deg: [180, -45, 90]
        hand: open
        on_arrival: power
        motion: approach
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 30}
        touch: {pads: [index, middle, ring, little], min: 0.3}
      - name: pull
        site: l_palm
        position: [0.30, -0.3572, 0.0811]
        rpy_deg: [180, -45, 90]
        hand: power
        motion: pull
        tolerance: {position: 0.03, angle_deg: 6}
        wrench: {force_max: 80}
