"""A flight process restarted after a SIGKILL finds the world as the robot left it: the physics
saved after every turn (a torn save leaves the one before), the hands gripping, the arms as soft
and the e-stop latched as the robot's own controller kept them, the mission's start for the judge, and the world
gone on for the time the flight was down."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flight.robot.interface import HandPreset
from flight.robot.sim.model import HAND_JOINTS
from flight.robot.sim.state_file import StateFile
from flight.simhost import SimHost
from shared.clock import ManualClock


def test_a_torn_save_leaves_the_one_before(tmp_path: Path):
    path = tmp_path / "state.bin"
    assert StateFile(path).read() is None
    f = StateFile(path)
    f.write({"n": 1, "blob": b"x" * 3000})
    f.write({"n": 2, "blob": b"y" * 3000})
    assert StateFile(path).read()["n"] == 2
    data = bytearray(path.read_bytes())
    data[100] ^= 0xFF  # the newest write (sequence 2: the first slot), cut part-way
    path.write_bytes(bytes(data))
    assert StateFile(path).read()["n"] == 1
    again = StateFile(path)  # a restarted writer goes on from the newest sequence
    again.write({"n": 3})
    assert StateFile(path).read()["n"] == 3


def _fingers(host: SimHost) -> np.ndarray:
    state = host.robot.joint_state()
    return np.array([state.get(n) for n in HAND_JOINTS["right"]])


def test_the_world_goes_on_after_a_restart_with_the_grip_and_the_latch_kept(tmp_path: Path):
    clock = ManualClock(5.0)
    host = SimHost(tmp_path, clock)
    host.on_mission_start(clock.now())
    host.robot.set_hand("right", HandPreset.POWER)
    host.robot.set_arm_stiffness("right", 0.5)  # soft, as in a contact motion
    host.robot.advance(1.5)
    host.tick()
    closed, grip = _fingers(host), host.robot.latched()
    host.robot.trigger_estop("operator e-stop")
    host.robot.advance(0.1)
    host.tick()  # saved; then SIGKILL: no close()
    physics_t = float(host.sim.data.time)

    later = ManualClock(clock.now() + 10.0)  # restarted 10 s later
    again = SimHost(tmp_path, later)
    assert again.restored and again.mission_started == 5.0
    assert again.truth()["mission_started"] == 5.0  # the judge still knows when the task began
    assert abs(float(again.sim.data.time) - physics_t - 10.0) < 0.01  # the world went on while it was down
    assert again.robot.latched()["hand_goal"] == grip["hand_goal"]  # still gripping
    assert again.robot.latched()["arm_stiffness"] == {"right": 0.5, "left": 1.0}  # and as soft as it was
    assert np.max(np.abs(_fingers(again) - closed)) < 0.05
    assert again.robot.fault_state().estop  # the latch outlived the flight software


def test_a_joint_fault_that_fired_before_the_crash_does_not_fire_again(tmp_path: Path):
    clock = ManualClock(0.0)
    faults = [{"name": "estop_fault", "params": {"at_s": 0.5}}]
    host = SimHost(tmp_path, clock, faults=faults)
    host.on_mission_start(clock.now())
    host.robot.advance(1.0)
    assert host.robot.fault_state().estop
    host.robot.reset()  # the operator's reset (the cause did not persist)
    host.robot.advance(0.1)
    host.tick()

    again = SimHost(tmp_path, ManualClock(clock.now() + 2.0), faults=faults)
    again.robot.advance(0.5)
    assert not again.robot.fault_state().estop
