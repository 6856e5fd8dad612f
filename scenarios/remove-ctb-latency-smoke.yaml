# The test suite's small sweep (tests/scenarios/test_latency_sweep.py, issue 8): the nominal
# mission over the lunar link on the accelerated mission clock, one seed, no faults, through the
# real sweep engine (the longer delays are measured by the paper sweeps at 3 and 22.3 min, and a
# ping over mars-far in tests/backbone/test_processes.py). Expected: success with one
# operator command and no help request within 180 s of simulated time, at most 2 KiB up and 64 KiB down, and the operator waits about one
# round trip more than the robot works. The larger sweeps are remove-ctb-paper and
# remove-ctb-vs-teleop (benchmarks, not tests).
name: remove-ctb-latency-smoke
description: Nominal remove-ctb over lunar, one seed, no faults.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
links: [lunar]
trials: 1
seed: 1
time_limit_s: 180
faults: []
