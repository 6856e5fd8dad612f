# "Stow the CTB" (issue 14): the robot must start holding a bag, so each trial first runs
# remove-ctb (its setup command: the bag taken out of the world's bag slot; reported apart in the
# summary's setup, not judged), then the task's one command, stow-ctb slot=<params.slot>, judged
# alone: the whole bag inside that slot's bay, resting on its shelf, out of the hand, never on the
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
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: lower-middle
    sideways_m: {uniform: [-0.03, 0.03]}
    depth_m: {uniform: [-0.02, 0.02]}
    yaw_deg: {uniform: [-3, 3]}
  # the upper slots hold anything; lower-left is behind the strap's way; lower-right is params.slot
  others:
    lower-left: empty
    lower-right: empty
    upper-left: {choice: [empty, box, single, half]}
    upper-middle: {choice: [empty, box, single, half]}
    upper-right: {choice: [empty, box, single, half]}
  markers: {dx_m: {uniform: [-0.002, 0.002]}, dy_m: {uniform: [-0.002, 0.002]}, rot_deg: {uniform: [-1, 1]}}
  sensing:
    light_intensity: {uniform: [0.8, 1.2]}
    light_tilt_deg: {uniform: [5, 35]}
    light_azimuth_deg: {uniform: [-180, 180]}
    pixel_noise: {uniform: [0, 2]}
    encoder_noise_rad: 0.0003
    odometry_noise_m: 0.0005
