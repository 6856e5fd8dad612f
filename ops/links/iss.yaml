# iss: ground to the International Space Station through geostationary relay satellites (TDRS).
# ~0.3 s one way (~0.6 s round trip), a little jitter, no loss worth modelling.
description: ISS via TDRS relay, ~0.3 s one way, small jitter.
defaults:
  delay_s: 0.3                                   # one-way light time + relay hops, s
  jitter: {distribution: normal, scale: 0.01}    # N(0, 10 ms); the link stays FIFO
up:
  bandwidth_bps: 25000000                        # Ku-band forward link, ~25 Mbit/s
down:
  bandwidth_bps: 300000000                       # Ku-band return link, ~300 Mbit/s
