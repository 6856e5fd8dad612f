"""The simulated sensors' imperfections: a camera's exposure, blur and pixel noise; encoder noise.

A real head camera does not give MuJoCo's clean render, nor a real encoder the joint's exact
angle. These are properties of the world a trial draws (``WorldSpec.sensing``), applied where
the robot's sensors read the simulation, so perception and the planner meet them as they would
on the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from flight.robot.sim.world_spec import SensingSpec

__all__ = ["CameraEffects", "EncoderNoise"]


@dataclass
class CameraEffects:
    """An ``after_capture`` hook: gain (exposure), Gaussian blur, then Gaussian pixel noise."""

    gain: float = 1.0
    blur_px: float = 0.0
    noise: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng([self.seed, 1])

    @staticmethod
    def needed(s: SensingSpec) -> bool:
        return s.exposure_gain != 1.0 or s.blur_px > 0.0 or s.pixel_noise > 0.0

    @classmethod
    def of(cls, s: SensingSpec) -> CameraEffects:
        return cls(s.exposure_gain, s.blur_px, s.pixel_noise, s.seed)

    def after_capture(self, sim: Any, camera: str, t: float, image: np.ndarray) -> np.ndarray:
        out = image.astype(np.float32) * self.gain
        if self.blur_px > 0.0:
            out = cv2.GaussianBlur(out, (0, 0), self.blur_px)
        if self.noise > 0.0:
            out += self._rng.normal(0.0, self.noise, out.shape).astype(np.float32)
        return np.clip(out + 0.5, 0, 255).astype(np.uint8)


class EncoderNoise:
    """Gaussian noise on what the joint encoders and the carriage odometry read (the joints
    themselves servo on their own true positions, as a drive's inner loop does)."""

    def __init__(self, s: SensingSpec, names: tuple[str, ...], linear: tuple[str, ...]) -> None:
        self._std = np.array([s.odometry_noise_m if n in linear else s.encoder_noise_rad for n in names])
        self._index = {n: i for i, n in enumerate(names)}
        self._rng = np.random.default_rng([s.seed, 2])
        self.active = bool(self._std.any())

    def read(self, names: tuple[str, ...], q: np.ndarray) -> np.ndarray:
        if not self.active:
            return q
        std = self._std[[self._index[n] for n in names]]
        return q + self._rng.normal(0.0, 1.0, len(q)) * std
