"""Zenoh key expressions. The same keys exist on the ground and on the flight network; the
link emulator is the only thing that moves samples from one network to the other."""

PREFIX = "r2"
UPLINK = f"{PREFIX}/up/bundle"  # ground -> flight bundles (commands, operator actions, acks)
DOWNLINK = f"{PREFIX}/down/bundle"  # flight -> ground bundles (events, reports, help, acks)
LINK_COUNTERS = f"{PREFIX}/link/counters"  # emulator counters, published on the ground network
