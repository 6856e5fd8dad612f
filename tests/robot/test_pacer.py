"""Simulated time against the mission clock: fast, shared-clock master, and paced."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from flight.robot.sim.pacer import Pacer
from shared.clock import ManualClock, SharedClock, WallClock
from tests.robot.conftest import make_rig


def test_fast_mode_advances_the_clock_by_the_simulated_time(rig) -> None:
    t0 = rig.robot.now()
    rig.robot.advance(0.5)
    rig.robot.advance(0.013)  # not a whole servo tick: the remainder carries over
    rig.robot.advance(0.003)
    assert rig.robot.now() - t0 == pytest.approx(0.516)
    assert abs(rig.sim.data.time - 0.516) < 0.004
    assert rig.robot.joint_state().stamp == rig.robot.now()


def test_master_freezes_the_shared_clock_while_physics_runs(tmp_path: Path) -> None:
    clock = SharedClock.create(tmp_path / "clock", rate=50.0, start=100.0)
    pacer = Pacer(clock, chunk=0.05)
    rates: list[float] = []
    t_start = clock.now()
    pacer.run(0.3, lambda h: rates.append(clock.rate), idle_after=False)
    assert rates and set(rates) == {0.0}
    frozen = clock.now()
    assert frozen - t_start == pytest.approx(0.3, abs=0.05 * 3)  # + what ran before the freeze
    time.sleep(0.02)
    assert clock.now() == frozen  # still frozen: the robot is not idle
    pacer.idle()
    assert clock.rate == 50.0
    time.sleep(0.02)
    assert clock.now() > frozen + 0.5


def test_a_robot_on_a_master_clock_moves_it_with_physics(tmp_path: Path) -> None:
    from flight.robot.sim.physics import Simulation
    from flight.robot.sim.robot import MujocoRobot

    clock = SharedClock.create(tmp_path / "clock", rate=0.0, start=10.0)
    robot = MujocoRobot(Simulation(), clock, pacer=Pacer(clock, idle_rate=0.0))
    robot.advance(1.0)
    assert clock.now() == pytest.approx(11.0, abs=1e-9)
    assert robot.now() == clock.now()


def test_paced_mode_follows_wall_time() -> None:
    pacer = Pacer(WallClock(), chunk=0.02)
    steps: list[float] = []
    t0 = time.monotonic()
    pacer.run(0.2, steps.append)
    assert time.monotonic() - t0 >= 0.19
    assert sum(steps) == pytest.approx(0.2)


def test_pacer_rejects_nonsense() -> None:
    with pytest.raises(ValueError):
        Pacer(ManualClock(), chunk=0.0)
    with pytest.raises(ValueError):
        Pacer(ManualClock()).run(-1.0, lambda h: None)
    assert np.isfinite(make_rig().robot.now())
