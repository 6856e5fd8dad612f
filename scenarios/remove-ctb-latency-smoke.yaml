# The test suite's small latency sweep (tests/scenarios/test_latency_sweep.py, issue 8): the
# nominal mission over the local and lunar links on the accelerated mission clock, one seed each,
# no faults (mars-far: tests/scenarios/test_mission.py, run alone). Expected: success with one
# operator command and no help request within 180 s of simulated time, at most 2 KiB up and 64 KiB down, and the operator waits about one
# round trip more than the robot works. The larger sweeps are remove-ctb-paper and
# remove-ctb-vs-teleop (benchmarks, not tests).
name: remove-ctb-latency-smoke
description: Nominal remove-ctb over local and lunar, one seed each, no faults.
mission: remove-ctb
mode: supervisory
links: [local, lunar]
trials: 1
seed: 1
time_limit_s: 180
faults: []
