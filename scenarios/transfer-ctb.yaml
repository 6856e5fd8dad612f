# "Transfer the CTB" (issue 14): one operator command; the robot takes the bag out of its slot
# (remove-ctb's steps) out of `from` (the slot the world drew for the bag), carries it 2.3 m to
# the second rack, locates that rack by its labels, checks by looking that `to` is free and stows
# the bag there, checking by looking that it is seated and retained. The judge: the whole bag
# inside to's bay of rack two, resting on its shelf on its bottom, out of the hand, never on the floor. Every
# trial's world leaves `to` empty (a world that fills it is refused). `scenarios run
# transfer-ctb` without --world or --param draws its world and takes its params from this
# file's.
name: transfer-ctb
description: Transfer the bag from rack one's lower-middle to rack two's over the lunar link, on a varied world.
mission: transfer-ctb
mode: supervisory
link: lunar
trials: 20
seed: 1
time_limit_s: 600
params: {from: $world.bag.slot, to: rack2-lower-middle}   # the transfer_ctb Block's params
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults: []
# The world of the paper's file (remove-ctb-paper.yaml), the bag in rack one's lower-middle
# (anywhere in it); rack two's lower-middle is params.to, every other slot holds anything.
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  rack2: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: lower-middle
    size: {choice: [single, single, half]}
    sideways_m: {uniform: [-0.05, 0.05]}
    depth_m: {uniform: [-0.03, 0.03]}
    yaw_deg: {uniform: [-8, 8]}
    mass_kg: {lognormal: [5.0, 0.45]}
    friction: {uniform: [0.15, 0.4]}
  others:
    lower-left: {choice: [empty, empty, box, single, half]}
    lower-right: {choice: [empty, empty, box, single, half]}
    upper-left: {choice: [empty, empty, box, single, half]}
    upper-middle: {choice: [empty, empty, box, single, half]}
    upper-right: {choice: [empty, empty, box, single, half]}
    rack2-lower-left: {choice: [empty, empty, box, single, half]}
    rack2-lower-middle: empty
    rack2-lower-right: {choice: [empty, empty, box, single, half]}
    rack2-upper-left: {choice: [empty, empty, box, single, half]}
    rack2-upper-middle: {choice: [empty, empty, box, single, half]}
    rack2-upper-right: {choice: [empty, empty, box, single, half]}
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
