"""The flight computer's thinking as mission time: CPU time measured, scaled, owed once."""

from __future__ import annotations

import time

import pytest

from flight.compute import ComputeMeter
from scenarios.mission import time_split


def _burn(cpu_s: float) -> None:
    end = time.thread_time() + cpu_s
    while time.thread_time() < end:
        pass


def test_cpu_work_is_counted_scaled_and_owed_once() -> None:
    meter = ComputeMeter(scale=3.0)
    with meter.measure():
        _burn(0.05)
    assert 0.15 <= meter.total_s < 0.3, meter.total_s
    owed = meter.take_owed()
    assert owed == pytest.approx(meter.total_s)
    assert meter.take_owed() == 0.0  # let pass once, not at every turn


def test_waiting_is_not_computing() -> None:
    meter = ComputeMeter()
    with meter.measure():
        time.sleep(0.2)  # blocked, not thinking: a loaded machine's waits are not the robot's
    assert meter.total_s < 0.05, meter.total_s


def test_nested_measures_count_once() -> None:
    meter = ComputeMeter()
    with meter.measure():
        with meter.measure():
            _burn(0.05)
    assert meter.total_s < 0.09, meter.total_s


@pytest.mark.parametrize("scale", [-1.0, float("nan"), 1000.0, "2"])
def test_a_bad_scale_is_refused(scale: object) -> None:
    with pytest.raises(ValueError, match="compute_scale must be in 0..100"):
        ComputeMeter(scale)  # type: ignore[arg-type]


def test_the_robots_time_is_split_into_moving_computing_and_its_waits() -> None:
    final = {"body": {"t": 150.0, "figures": {"compute_s": 12.0, "waiting_s": 40.0}}}
    split = time_split(final, started=10.0, task_time_s=None)
    # on board 140 s, of which 40 s paused for the operator: 100 s of work, 12 s of it thinking
    assert split == {"robot_time_s": 100.0, "compute_s": 12.0, "moving_s": 88.0, "waiting_on_board_s": 40.0}
    assert time_split(None, None, None)["robot_time_s"] is None
