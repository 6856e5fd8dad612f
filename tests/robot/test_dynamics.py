"""R2-like drives: no joint moves faster than its speed limit whatever it is commanded, the
fingers take at least half a second to close, the carriage lifts the whole robot within its
slide's speed and range, the arm links carry their own weight and hold
their posture through the controller's gravity feed-forward (even with a soft arm), the drives'
torque stays within its limits, and those limits hold the arm with a 15 kg bag."""

from __future__ import annotations

import numpy as np
import pytest

from flight.planning.kinematics import Kinematics
from flight.robot.hands import preset_targets
from flight.robot.description import CARRIAGE_Z_RANGE, LIMITS
from flight.robot.interface import HandPreset, JointTrajectory
from flight.robot.sim import model as robot_model
from flight.robot.sim.controller import CONTROL_DT
from tests.robot.conftest import make_rig
from tests.robot.scripting import station

FINGERS = {n for side in robot_model.HAND_JOINTS.values() for n in side}
BODY = tuple(n for n in robot_model.JOINT_NAMES if n not in FINGERS)
ARM = robot_model.ARM_JOINTS["right"]


def _speed_limits(names: tuple[str, ...]) -> np.ndarray:
    return np.array([LIMITS[n].speed for n in names])


def _peak_speeds(robot, names: tuple[str, ...], seconds: float) -> np.ndarray:
    """The largest |qvel| of each joint, read every servo tick for ``seconds``."""
    idx = [robot.joint_names().index(n) for n in names]
    peak = np.zeros(len(names))
    for _ in range(int(round(seconds / CONTROL_DT))):
        robot.advance(CONTROL_DT)
        peak = np.maximum(peak, np.abs(robot.joint_state().velocity[idx]))
    return peak


def test_a_jump_of_every_body_joint_is_followed_within_the_speed_limits() -> None:
    rig = make_rig()
    robot = rig.robot
    start = np.array([robot.joint_state().get(n) for n in BODY])
    jump = {n: 0.6 if n not in ("carriage_x", "carriage_y") else 0.3 for n in BODY}
    goal = np.clip(start + np.array([jump[n] for n in BODY]), *np.array(
        [[robot_model.joint_specs()[n].lower for n in BODY], [robot_model.joint_specs()[n].upper for n in BODY]]))
    robot.command_positions(BODY, goal)
    peak = _peak_speeds(robot, BODY, 4.0)
    limits = _speed_limits(BODY)
    assert np.all(peak <= limits), {n: (round(p, 3), round(v, 3)) for n, p, v in zip(BODY, peak, limits) if p > v}
    assert np.all(peak >= 0.8 * limits), "the joints moved at their limits, not slower"
    robot.advance(4.0)
    reached = np.array([robot.joint_state().get(n) for n in BODY])
    assert np.max(np.abs(reached - goal)) < 0.01  # it got there in the end


def test_a_trajectory_faster_than_the_limits_is_slowed_not_tracked_as_an_error() -> None:
    rig = make_rig()
    robot = rig.robot
    q0 = np.array([robot.joint_state().get(n) for n in ARM])
    q1 = q0 + np.array([0.5, -0.3, 0.4, 0.6, -0.5, 0.4, -0.4])
    robot.start_trajectory(JointTrajectory(ARM, np.array([0.0, 0.2]), np.vstack([q0, q1])))  # ~3 rad/s asked
    peak = _peak_speeds(robot, ARM, 3.0)
    assert np.all(peak <= _speed_limits(ARM)), np.degrees(peak)
    status = robot.trajectory_status()
    assert not status.active and status.aborted_reason is None and status.progress == 1.0
    assert status.tracking_error < 0.05, status
    assert np.max(np.abs(np.array([robot.joint_state().get(n) for n in ARM]) - q1)) < 0.01


def test_fingers_take_at_least_half_a_second_to_close() -> None:
    rig = make_rig()
    robot = rig.robot
    hand = robot_model.HAND_JOINTS["right"]
    idx = [robot.joint_names().index(n) for n in hand]
    start = robot.joint_state().position[idx]
    goal = np.array(list(preset_targets(HandPreset.POWER, hand).values()))
    robot.set_hand("right", HandPreset.POWER)
    t0, closed = robot.now(), None
    while robot.now() - t0 < 3.0:
        robot.advance(CONTROL_DT)
        if np.max(np.abs(robot.joint_state().position[idx] - goal)) < 0.05:
            closed = robot.now() - t0
            break
    assert closed is not None, "the hand never closed in free air"
    assert 0.5 <= closed <= 1.5, closed
    assert np.max(np.abs(goal - start)) > 1.0  # a real close, not a twitch


def test_arm_links_have_no_gravcomp_and_the_arm_holds_its_posture_even_soft() -> None:
    rig = make_rig()
    m = rig.sim.model
    robot_bodies = [b for b in range(m.nbody) if m.body_rootid[b] == rig.sim.world.body("carriage")]
    assert robot_bodies and all(m.body_gravcomp[b] == 0 for b in robot_bodies)
    robot = rig.robot
    ready = {n: v for n, v in station().items() if n in ARM}
    ready["r_joint0"] = -1.2  # the arm raised forward: the shoulder carries its whole weight
    robot.command_positions(tuple(ready), np.array(list(ready.values())))
    robot.advance(6.0)
    held = np.array([robot.joint_state().get(n) for n in ARM])
    assert np.max(np.abs(held - np.array(list(ready.values())))) < 0.005
    robot.set_arm_stiffness("right", 0.1)  # as soft as a contact step's arm, and softer
    robot.advance(2.0)
    sag = np.max(np.abs(np.array([robot.joint_state().get(n) for n in ARM]) - held))
    assert sag < 0.005, sag  # without the feed-forward: ~0.2 rad
    state = robot.joint_state()
    kin = Kinematics(robot_model.robot_mjcf())
    gravity = kin.gravity(kin.q_of(state))[kin.v_indices(ARM)]
    effort = np.array([state.effort[state.names.index(n)] for n in ARM])
    assert abs(gravity[0]) > 10.0 and np.allclose(effort, gravity, atol=1.0)  # the drives hold the weight
    with pytest.raises(ValueError, match="stiffness"):
        robot.set_arm_stiffness("right", 0.0)


def test_a_drive_never_gives_more_than_its_torque_limit() -> None:
    rig = make_rig()
    robot, m, d = rig.robot, rig.sim.model, rig.sim.data
    hand = rig.sim.world.body("r_hand")
    limits = np.array([LIMITS[n].torque for n in ARM])
    idx = [robot.joint_names().index(n) for n in ARM]
    start = np.array([robot.joint_state().get(n) for n in ARM])
    d.xfrc_applied[hand, :3] = [0.0, 0.0, -900.0]  # ~90 kg hanging from the hand: more than it can hold
    worst = np.zeros(len(ARM))
    for _ in range(100):
        robot.advance(CONTROL_DT)
        worst = np.maximum(worst, np.abs(robot.joint_state().effort[idx]))
    assert np.all(worst <= limits + 1e-6), dict(zip(ARM, worst))
    assert np.any(worst >= limits - 1e-6)  # some drive was saturated ...
    moved = np.abs(np.array([robot.joint_state().get(n) for n in ARM]) - start)
    assert np.max(moved) > 0.05  # ... and the arm gave way
    applied = d.actuator_force[[m.actuator(f"{n}_servo").id for n in ARM]] + d.qfrc_applied[
        [m.jnt_dofadr[m.joint(n).id] for n in ARM]]
    assert np.all(np.abs(applied) <= limits + 1e-6)  # servo plus feed-forward, as the sim applies them


@pytest.mark.parametrize("posture", ["ready", "reach"])
def test_the_torque_limits_hold_the_arm_with_a_15_kg_bag(posture: str) -> None:
    kin = Kinematics(robot_model.robot_mjcf())
    joints = station()
    if posture == "reach":  # the arm straight out in front, the worst lever for the shoulder
        joints.update({"r_joint0": -np.pi / 2, "r_joint1": 0.0, "r_joint3": 0.0})
    names = tuple(joints)
    q = kin.q_from(names, np.array([joints[n] for n in names]))
    jac = kin.jacobian(q, "r_palm")[:3]
    bag = np.array([0.0, 0.0, -15.0 * 9.81])
    need = kin.gravity(q) - jac.T @ bag  # the joints' torque to hold the arm and the bag still
    need = np.abs(need[kin.v_indices(ARM)])
    limits = np.array([LIMITS[n].torque for n in ARM])
    assert np.all(need < limits), dict(zip(ARM, need.round(1)))
    assert need.max() > 50.0  # a real load (not a posture that hangs on the joints' axes)


def test_the_carriage_lifts_and_lowers_the_robot_within_its_slide_limits() -> None:
    rig = make_rig()
    robot = rig.robot
    lift = ("carriage_z",)
    spec = robot_model.joint_specs()["carriage_z"]
    assert (spec.lower, spec.upper) == CARRIAGE_Z_RANGE and spec.speed == LIMITS["carriage_z"].speed
    robot.command_positions(lift, np.array([0.3]))
    up = _peak_speeds(robot, lift, 4.0)
    state = robot.joint_state()
    assert state.get("carriage_z") == pytest.approx(0.3, abs=0.003)  # the drive carries the robot's weight
    weight = float(rig.sim.model.body_subtreemass[rig.sim.world.body("carriage")] * 9.81)
    assert state.effort[state.names.index("carriage_z")] == pytest.approx(weight, rel=0.02)
    assert robot.base_in_odom().position[2] == pytest.approx(0.3, abs=0.003)  # the cameras' base rose with it
    robot.command_positions(lift, np.array([-0.5]))  # below the slide's range: to its bottom, going down with gravity
    down = _peak_speeds(robot, lift, 4.0)
    limit = LIMITS["carriage_z"].speed
    assert 0.8 * limit <= up[0] <= limit and 0.8 * limit <= down[0] <= limit, (up, down)
    assert robot.joint_state().get("carriage_z") == pytest.approx(CARRIAGE_Z_RANGE[0], abs=0.003)
