# lunar: Earth-Moon link, 1.28 s one-way light time, 1 % independent loss each way.
description: Earth-Moon, 1.28 s one way, 1 % loss.
defaults:
  delay_s: 1.28
  jitter: {distribution: normal, scale: 0.005}
  loss: {model: independent, p: 0.01}           # each message lost with p = 1 %
up:
  bandwidth_bps: 2000000                         # S-band command link, 2 Mbit/s
  queue_bytes: 1048576                           # transmit queue; full -> dropped and counted
down:
  bandwidth_bps: 10000000                        # telemetry/video return, 10 Mbit/s
  queue_bytes: 4194304
