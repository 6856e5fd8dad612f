# The restraint's buckle housing at the strap's free end (0.03 deep x 0.09 wide x 0.15 high).
# Object frame: origin at the housing centre, +x out of its front face (x = 0.015), +z up. The
# push button stands 6 mm proud, front centre (0.021, 0, -0.03), r 0.009, pressed along -x; it
# releases at 3 mm of travel (the world's buckle force, 15 N nominal); then the strap's
# retractor pulls the housing away along -y until it is clear of the bag. The face band runs on
# the bag's face (x = -0.0185 .. -0.0105) from the housing's side at z = -0.03 to the rack wall,
# 0.59 m for the nominal bag (flight/robot/sim/restraint.py). The harness's top band and left
# wrap lie within 9 mm of the bag's top and left faces and leave with the housing; the catch is
# beside the bag's right face, behind its front. The press aims 17 mm past the button's face:
# the arm presses soft (the executor's contact stiffness), so those millimetres become the push
# force (~35 N on the housing, under the 60 N the watch allows); the 15 N button lets go on the
# way. (A 25 N buckle needs a deeper aim, and at 22 mm a press on the strap below a low marker
# knocked the bag so it was later dropped.)
#
# Point frame (docs/contracts.md): +z along the push, out of the index fingertip. The push is
# along -x of the buckle, so +z = -x; any turn about the push axis will do (free_yaw: any).
# A button a few centimetres over a shelf (a half CTB's strap, or an estimate below it) leaves
# no room under the hand and the wrist for the straight push: the `_from_above` sets push the
# same point from 30 deg above the button's axis (rpy [180, 60, 0]: +z = (-cos 30, 0, -sin 30)),
# from the same standoffs along that line; 87 % of the push goes along the button's travel
# and the finger pad's friction holds it on the cap.
name: restraint_buckle
description: strap buckle with a push button that releases the restraint
collision:
  - {name: housing, shape: box, extents: [0.03, 0.09, 0.15]}
  - {name: button, shape: cylinder, radius: 0.009, length: 0.006, position: [0.018, 0, -0.03], rpy_deg: [0, 90, 0]}
  - {name: strap, shape: box, extents: [0.008, 0.59, 0.04], position: [-0.0145, -0.34, -0.03]}
waypoint_sets:
  press_button:
    description: right index finger (POINT preset) pushes the button in along its axis, then backs off
    waypoints:
      - name: prepress
        site: r_point
        position: [0.08, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: press
        site: r_point
        position: [0.005, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_min: 8, force_max: 60}
      - name: retreat
        site: r_point
        position: [0.08, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: retreat
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 40}
  probe_button:
    description: the same push from a 24 mm standoff, for feeling around the button (a tactile search's probes)
    waypoints:
      - name: prepress
        site: r_point
        position: [0.045, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: press
        site: r_point
        position: [0.005, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_min: 8, force_max: 60}
      - name: retreat
        site: r_point
        position: [0.045, 0, -0.03]
        rpy_deg: [180, 90, 0]
        hand: point
        motion: retreat
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 40}
  press_button_from_above:
    description: the press_button push from 30 deg above its axis (a low button, the hand clear of the shelf)
    waypoints:
      - name: prepress
        site: r_point
        position: [0.0721, 0, -0.0005]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: press
        site: r_point
        position: [0.0071, 0, -0.038]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_min: 8, force_max: 60}
      - name: retreat
        site: r_point
        position: [0.0721, 0, -0.0005]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: retreat
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 40}
  probe_button_from_above:
    description: the probe_button push from 30 deg above its axis
    waypoints:
      - name: prepress
        site: r_point
        position: [0.0418, 0, -0.018]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: free
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 15}
      - name: press
        site: r_point
        position: [0.0071, 0, -0.038]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: approach
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_min: 8, force_max: 60}
      - name: retreat
        site: r_point
        position: [0.0418, 0, -0.018]
        rpy_deg: [180, 60, 0]
        hand: point
        motion: retreat
        free_yaw: any
        tolerance: {position: 0.01, angle_deg: 3}
        wrench: {force_max: 40}
