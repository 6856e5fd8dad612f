# The seed paper's experiment (section V): "Remove the CTB from the rack" with one operator
# command, repeated 20 times. Paper: 85 % succeeded with no help, 10 % asked for help (the
# restraint was localized slightly low; the operator nudged the template and resumed), 5 % failed
# on a software e-stop fault. Here the help case is a restraint marker placed 1-3 cm low and the
# failure an injected e-stop, each drawn per trial from the trial seed with the paper's shares.
# Base seed 1085 is one where the draw over seeds 1085..1104 gives exactly the paper's counts
# (2 trials with the marker low, 1 with the e-stop, none with both); other seeds vary binomially.
name: remove-ctb-paper
description: The paper's 20 trials over the lunar link, with its help and e-stop cases.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
link: lunar
trials: 20
seed: 1085
time_limit_s: 300            # the paper: "This entire process lasts fewer than 5 minutes."
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}   # "less than one minute"
  correction_error_mm: 3.0
  max_interactions: 3
faults:
  - name: marker_displaced   # "the localization of the restraint was slightly lower"
    probability: 0.10
    params:
      object: restraint
      offset_m: [0, 0, {uniform: [-0.03, -0.01]}]
  - name: estop_fault        # "a fault causing a software e-stop ... a failed attempt"
    probability: 0.05
    params:
      at_s: {uniform: [5, 30]}   # mission seconds from the start of the task: while the robot works (it takes ~35 s)
reference:
  source: seed paper, section V (20 trials)
  success: 0.85
  success_with_help: 0.10
  failed: 0.05
# The world each trial draws from its seed (scenarios/world_draw.py; ranges: world_spec.py FIELDS).
# The bag sits in any slot of the lower shelf: the robot stands where its templates say. The
# upper shelf (1.83 m) is not drawn: the carriage lifts the robot to it, but a single CTB there is
# 3 cm under the rack's top, no room for the hand over its front handle (remove-ctb-upper.yaml).
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: {choice: [lower-left, lower-middle, lower-right]}
    size: {choice: [single, single, half]}
    sideways_m: {uniform: [-0.05, 0.05]}
    depth_m: {uniform: [-0.03, 0.03]}
    yaw_deg: {uniform: [-8, 8]}
    mass_kg: {lognormal: [5.0, 0.45]}      # most bags ~5 kg packed; clipped to 1.8..15
    friction: {uniform: [0.15, 0.4]}       # Nomex on an aluminium shelf
  others: {choice: [empty, empty, box, single, half]}
  restraint: {buckle_force_n: {uniform: [10, 25]}, strap_tension_n: {uniform: [8, 20]}}
  markers: {dx_m: {uniform: [-0.003, 0.003]}, dy_m: {uniform: [-0.003, 0.003]}, rot_deg: {uniform: [-2, 2]}}
  sensing:
    light_intensity: {uniform: [0.7, 1.3]}
    light_tilt_deg: {uniform: [5, 35]}
    light_azimuth_deg: {uniform: [-180, 180]}
    exposure_gain: {uniform: [0.85, 1.15]}
    pixel_noise: {uniform: [0, 3]}
    blur_px: {uniform: [0, 0.7]}
    encoder_noise_rad: 0.0003
    odometry_noise_m: 0.0005
