# "Remove the CTB from the rack" over the lunar link with every fault the world offers, each in
# a share of the trials with its parameters drawn per trial (each fault has its own random
# stream, so the shares hold independently). The robot should recover on its own from most:
# a low marker (tactile search), errant detections (the Transform Supervisor's filter), a few
# failed plans and dropped motions (the watchers), a camera dropout and a link outage (it waits
# and goes on), a flight process killed mid-step (restarted, it resumes from its journal); an
# e-stop needs the operator's reset.
name: remove-ctb-faults
description: Every fault type, in a share of the trials each, over the lunar link.
mission: remove-ctb
params: {slot: $world.bag.slot}   # the remove_ctb Block's: the operator names the bag's slot
mode: supervisory
link: lunar
trials: 20
seed: 2000
time_limit_s: 300
operator:
  response_time_s: {distribution: lognormal, median: 20, sigma: 0.4}
  correction_error_mm: 3.0
  max_interactions: 3
  estop_response: reset
faults:
  - name: marker_displaced
    probability: 0.15
    params: {object: restraint, offset_m: [0, 0, {uniform: [-0.03, -0.01]}]}
  - name: marker_noise
    probability: 0.15
    params: {std_m: {uniform: [0.0005, 0.002]}, std_deg: {uniform: [0.2, 1.0]}}
  - name: errant_detections
    probability: 0.15
    params: {share: {uniform: [0.05, 0.2]}}
  - name: stiff_buckle
    probability: 0.1
    params: {force_n: {uniform: [16, 22]}}
  - name: bag_friction
    probability: 0.1
    params: {mu: {uniform: [0.3, 0.6]}}
  - name: plan_failures
    probability: 0.15
    params: {count: {uniform: [1, 3]}}
  - name: exec_failures
    probability: 0.15
    params: {count: {uniform: [1, 2]}}
  - name: estop_fault
    probability: 0.1
    params: {at_s: {uniform: [5, 30]}}
  - name: camera_dropout
    probability: 0.1
    params: {start_s: {uniform: [0, 20]}, duration_s: {uniform: [1, 5]}}
  - name: link_outage
    probability: 0.1
    params: {start_s: {uniform: [0, 20]}, duration_s: {uniform: [10, 60]}}
  - name: flight_crash
    probability: 0.1
    params: {step: pull_bag, restart_after_s: {uniform: [5, 30]}, after_s: {uniform: [0, 5]}}
