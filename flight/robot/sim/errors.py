"""Errors the simulated robot raises where a real controller would refuse or a sensor would fail.

Both derive from RuntimeError, so autonomy code can catch them without importing the simulator.
"""

from __future__ import annotations


class RobotFault(RuntimeError):
    """A command was refused: the software e-stop is latched (reset it once the cause is gone)."""


class CameraDropout(RuntimeError):
    """The camera delivered no image (a dropout); try again later."""
