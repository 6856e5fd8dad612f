# remove-ctb on the upper shelf (issue 12: "a bag in any slot"): the paper's world with the bag
# drawn in a slot of the upper shelf (1.83 m), over the lunar link, no injected faults. The
# robot stands where its templates say, the carriage lifted to the bag.
name: remove-ctb-upper
description: remove-ctb with the bag on the upper shelf, the paper's world, lunar link, no faults.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
link: lunar
trials: 6
seed: 8000
time_limit_s: 300
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults: []
# The world each trial draws from its seed (scenarios/world_draw.py; ranges: world_spec.py FIELDS).
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: {choice: [upper-left, upper-middle, upper-right]}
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
