# The far end of the paper's "restraint localized slightly low": its marker 3.0-3.1 cm low sits
# behind the buckle button's housing, so perception never places the restraint's template (the
# paper scenario draws this in ~5 % of its low-marker trials, ~0.5 % of all). Expected: the look
# step asks once ("no template for restraint"), the operator places the template where the
# snapshot shows the restraint (`place`), and the robot finishes: success with one help request.
name: remove-ctb-hidden-marker
description: The restraint marker 3.0-3.1 cm low, hidden behind the button, in every trial.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
link: lunar
trials: 6
seed: 500
time_limit_s: 300
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults:
  - name: marker_displaced
    probability: 1.0
    params:
      object: restraint
      offset_m: [0, 0, {uniform: [-0.031, -0.030]}]
