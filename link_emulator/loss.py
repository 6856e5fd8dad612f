"""Loss models, stepped once per message put on the air."""

from __future__ import annotations

import random
from typing import Protocol

from shared.link_profile import Loss


class LossModel(Protocol):
    def lost(self) -> bool:
        """Decide the fate of the next message."""
        ...


class IndependentLoss:
    """Each message lost with the same probability, independently of the others."""

    def __init__(self, p: float, rng: random.Random) -> None:
        self._p = p
        self._rng = rng

    def lost(self) -> bool:
        return self._rng.random() < self._p


class GilbertElliottLoss:
    """A two-state Markov chain (good/bad) with a loss probability per state: losses come in
    bursts whose mean length follows from ``p_bad_to_good``. Starts in its stationary
    distribution so a short run is not biased towards the good state."""

    def __init__(self, spec: Loss, rng: random.Random) -> None:
        self._spec = spec
        self._rng = rng
        self.bad = rng.random() < spec.stationary_bad

    def lost(self) -> bool:
        spec = self._spec
        lost = self._rng.random() < (spec.loss_in_bad if self.bad else spec.loss_in_good)
        flip = spec.p_bad_to_good if self.bad else spec.p_good_to_bad
        if self._rng.random() < flip:
            self.bad = not self.bad
        return lost


def make_loss(spec: Loss, rng: random.Random) -> LossModel:
    if spec.model == "gilbert_elliott":
        return GilbertElliottLoss(spec, rng)
    return IndependentLoss(spec.p, rng)
