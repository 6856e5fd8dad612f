"""Jitter samplers: the random part of a message's one-way delay."""

from __future__ import annotations

import math
import random

from shared.link_profile import Jitter


def sample_jitter(spec: Jitter, rng: random.Random) -> float:
    """One jitter sample in seconds (may be negative for uniform/normal; the channel clamps
    the total delay at zero)."""
    dist = spec.distribution
    if dist == "none":
        return 0.0
    if dist == "uniform":
        return rng.uniform(-spec.scale, spec.scale)
    if dist == "normal":
        return rng.gauss(0.0, spec.scale)
    if dist == "exponential":
        return rng.expovariate(1.0 / spec.scale)
    if dist == "lognormal":
        return rng.lognormvariate(math.log(spec.scale), spec.sigma)
    raise ValueError(f"unknown jitter distribution {dist!r}")
