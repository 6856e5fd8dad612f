# outage-burst: an asymmetric Earth-Moon link (2 s up through a relay, 1.28 s down) with bursty
# loss on the downlink and one 5-minute loss of signal that no plan announced (a fault): the
# case where a delivery layer takes an outage for loss.
#
# Gilbert-Elliott loss down, stepped once per message: nothing lost in the good state, every
# message in the bad one. Stationary share of the bad state = 0.2 / (0.2 + 0.3) = 0.4, so the
# long-run loss is 40 %; the bad state lasts 1 / 0.3 = 3.3 messages on average.
description: 2 s up, 1.28 s down, 40 % Gilbert-Elliott burst loss down, a 5-minute outage at 60 s.
defaults:
  jitter: {distribution: normal, scale: 0.005}
  outages:                                       # from the emulator's start, mission seconds
    - {start_s: 60, duration_s: 300}
up:
  delay_s: 2.0
  bandwidth_bps: 2000000
down:
  delay_s: 1.28
  loss:
    model: gilbert_elliott
    p_good_to_bad: 0.2
    p_bad_to_good: 0.3
    loss_in_good: 0.0
    loss_in_bad: 1.0
  bandwidth_bps: 10000000
  queue_bytes: 4194304
