# Supervisory control against teleoperation (issue 7): the same task over the same link, once
# from one command, once commanded step by step from the ground (each step's result and a camera
# frame awaited before the next). Sweep it over one-way delays, e.g.
#   scenarios sweep scenarios/remove-ctb-vs-teleop.yaml --latency 1.28,180,1338
# The time limit is generous on purpose: teleoperation needs about one round trip per step.
name: remove-ctb-vs-teleop
description: Nominal remove-ctb, supervisory and teleoperated, no injected faults.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: [supervisory, teleop]
link: lunar
trials: 2
seed: 1
time_limit_s: 100000
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults: []
