"""The link emulator: a user-space store-and-forward bridge between the ground and the flight
Zenoh networks that applies a link profile (delay, jitter, loss, duplication, reordering,
bandwidth, outages) per direction, deterministically from a seed."""
