"""The flight world rig for perception tests (shared with the benchmark)."""

from scenarios.bench.perception import FlightWorld

__all__ = ["FlightWorld"]
