# The nominal mission (issue 7, "must show"): lunar link, 5 seeds, no faults. Expected: success
# with one operator command and no help request, within 180 s of simulated time, at most 2 KB up
# and 64 KB down. The time limit is that 180 s bound, so a slower run counts as failed.
name: remove-ctb-nominal
description: Nominal remove-ctb over the lunar link, no injected faults.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
link: lunar
trials: 5
seed: 1
time_limit_s: 180
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
faults: []
