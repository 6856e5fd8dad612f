# lunar-lossy: the lunar link with 30 % independent loss each way (a stress case for the
# delivery protocol: plain retransmit-on-timeout costs a round trip per loss).
description: Earth-Moon, 1.28 s one way, 30 % independent loss each way.
defaults:
  delay_s: 1.28
  jitter: {distribution: normal, scale: 0.005}
  loss: {model: independent, p: 0.30}
up:
  bandwidth_bps: 2000000
down:
  bandwidth_bps: 10000000
  queue_bytes: 4194304
