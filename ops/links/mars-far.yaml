# mars-far: Earth-Mars near conjunction, 22.3 min one way (44.6 min round trip). Run it on an
# accelerated SharedClock (--clock PATH) to finish in seconds of wall time.
description: Earth-Mars far, 1338 s (22.3 min) one way, orbiter relay bandwidth.
defaults:
  delay_s: 1338.0                                # 22.3 minutes
  jitter: {distribution: uniform, scale: 0.05}
up:
  bandwidth_bps: 256000
  queue_bytes: 1048576
down:
  bandwidth_bps: 512000
  queue_bytes: 4194304
