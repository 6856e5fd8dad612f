# "Inspect the rack" (issue 14): one operator command; the robot looks into every slot and reports
# which hold a bag, each with its estimated pose and how sure. The judge compares the report with
# the world's truth: every slot right (bag or no bag: 0 missed, 0 phantom), each bag within 1 cm.
# `scenarios run inspect-rack` without --world draws its world from this file's world: section.
name: inspect-rack
description: Inspect every slot of the rack over the lunar link, on a varied world.
mission: inspect-rack
mode: supervisory
link: lunar
trials: 20
seed: 1
time_limit_s: 300
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
params: {observe_s: 3.0}   # the inspect_rack Block's: how long it looks into each slot
faults: []
# The target bag (the ctb, with its restraint) in any slot; every other slot empty, a box
# (unmarked: no bag), or a single or half bag carrying its slot's markers (ops/objects.yaml).
world:
  rack: {dx_m: {uniform: [-0.02, 0.02]}, dy_m: {uniform: [-0.02, 0.02]}, yaw_deg: {uniform: [-1, 1]}}
  bag:
    slot: {choice: [lower-left, lower-middle, lower-right, upper-left, upper-middle, upper-right]}
    size: {choice: [single, single, half]}
    sideways_m: {uniform: [-0.05, 0.05]}
    depth_m: {uniform: [-0.03, 0.03]}
    yaw_deg: {uniform: [-8, 8]}
  others: {choice: [empty, box, single, half]}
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
