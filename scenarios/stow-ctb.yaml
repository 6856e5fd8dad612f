# "Stow the CTB" (issue 14): the robot must start holding a bag, so each trial first runs
# remove-ctb (its setup command: the bag taken out of the world's bag slot; reported apart in the
# summary's setup, not judged), then the task's one command, stow-ctb slot=<params.slot>, judged
# alone: the whole bag inside that slot's bay, resting on its shelf on its bottom, out of the hand, never on the
# floor; its help requests and task time are the stow's. Every trial's world leaves that slot empty
# (a world that fills it is refused before any trial runs).
name: stow-ctb
description: Stow a held bag in lower-right over the lunar link (the setup, remove-ctb from lower-middle, judged apart).
mission: stow-ctb
mode: supervisory
link: lunar
trials: 20
seed: 1
time_limit_s: 600
params: {slot: lower-right}   # the stow_ctb Block's params (scenarios/mission_params.py)
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults: []
# The world of the paper's file (remove-ctb-paper.yaml): any bag, anywhere in its slot.
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: lower-middle
    size: {choice: [single, single, half]}
    sideways_m: {uniform: [-0.05, 0.05]}
    depth_m: {uniform: [-0.03, 0.03]}
    yaw_deg: {uniform: [-8, 8]}
    mass_kg: {lognormal: [5.0, 0.45]}      # as the paper's file: most bags ~5 kg packed; 1.8..15
    friction: {uniform: [0.15, 0.4]}
  # lower-right is params.slot; every other slot holds anything
  others:
    lower-left: {choice: [empty, empty, box, single, half]}
    lower-right: empty
    upper-left: {choice: [empty, empty, box, single, half]}
    upper-middle: {choice: [empty, empty, box, single, half]}
    upper-right: {choice: [empty, empty, box, single, half]}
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
