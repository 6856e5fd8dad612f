# mars-near: Earth-Mars at closest approach, 3 min one-way light time, relayed by a Mars
# orbiter. Relay passes run at kbit/s to a few Mbit/s; a 64 KB downlink takes ~1 s here.
description: Earth-Mars near opposition, 180 s one way, orbiter relay bandwidth.
defaults:
  delay_s: 180.0                                 # 3 minutes
  jitter: {distribution: uniform, scale: 0.05}   # U(-50 ms, +50 ms)
up:
  bandwidth_bps: 256000                          # 256 kbit/s command uplink
  queue_bytes: 1048576
down:
  bandwidth_bps: 512000                          # 512 kbit/s relay return
  queue_bytes: 4194304
