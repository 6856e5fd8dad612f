# disrupted: the lunar link with bursty loss and a contact plan with two one-minute
# loss-of-signal windows (e.g. antenna handovers). Everything sent inside a window is lost.
#
# Gilbert-Elliott loss, stepped once per message: in the good state nothing is lost, in the
# bad state 90 %. Stationary share of the bad state = p_good_to_bad / (p_good_to_bad +
# p_bad_to_good) = 0.05 / 0.15 = 1/3, so the long-run loss is 0.9 / 3 = 30 %; the bad state
# lasts 1 / p_bad_to_good = 10 messages on average.
description: Earth-Moon delay, Gilbert-Elliott bursty loss averaging 30 %, two 1-min outages.
defaults:
  delay_s: 1.28
  jitter: {distribution: normal, scale: 0.005}
  loss:
    model: gilbert_elliott
    p_good_to_bad: 0.05
    p_bad_to_good: 0.10
    loss_in_good: 0.0
    loss_in_bad: 0.9
  outages:                                       # from the emulator's start (outages_from: start), mission seconds
    - {start_s: 60, duration_s: 60}
    - {start_s: 240, duration_s: 60}
up:
  bandwidth_bps: 2000000
down:
  bandwidth_bps: 10000000
  queue_bytes: 4194304
