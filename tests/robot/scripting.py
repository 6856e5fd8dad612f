"""Test-only scripted motions through the robot interface (targets from ground truth)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from flight.robot.description import command_speeds
from flight.robot.interface import JointTrajectory
from flight.robot.sim import model as robot_model
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from tests.robot.ik_helper import solve_ik

MAP = Path(__file__).resolve().parents[2] / "ops" / "map.yaml"


def station(name: str = "rack_front") -> dict[str, float]:
    doc = yaml.safe_load(MAP.read_text())["stations"][name]
    joints = dict(doc["joints"])
    for posture in (doc.get("arms") or {}).values():
        joints.update(posture)
    return joints


def within_limits(names: tuple[str, ...], path: np.ndarray, duration: float, peak: float = 1.0) -> float:
    """``duration``, or longer if a path evenly timed over it (its fastest stretch ``peak`` times
    the mean speed) would ask a joint for more than its command speed."""
    step = np.max(np.abs(np.diff(path, axis=0)), axis=0) * (len(path) - 1)
    return max(duration, float(np.max(peak * step / np.array(command_speeds(names)))))


def move(robot: MujocoRobot, targets: dict[str, float], duration: float, *, settle: float = 0.3) -> None:
    """Straight joint-space move to ``targets`` over ``duration`` s (longer if the joints' speed
    limits need it), then wait ``settle`` s."""
    names = tuple(targets)
    state = robot.joint_state()
    q0 = np.array([state.get(n) for n in names])
    q1 = np.array([targets[n] for n in names])
    duration = within_limits(names, np.vstack([q0, q1]), duration, peak=1.5)
    s = np.linspace(0.0, 1.0, 21)
    smooth = 3 * s**2 - 2 * s**3
    robot.start_trajectory(JointTrajectory(names, s * duration, q0 + np.outer(smooth, q1 - q0)))
    run_until_done(robot, duration + 5.0)
    robot.advance(settle)


def run_until_done(robot: MujocoRobot, timeout: float) -> None:
    t = 0.0
    while robot.trajectory_status().active and t < timeout:
        robot.advance(0.1)
        t += 0.1


def go_to_station(robot: MujocoRobot, name: str = "rack_front", duration: float = 3.0) -> None:
    move(robot, station(name), duration)


def cartesian_move(robot: MujocoRobot, sim: Simulation, site: str, side: str, target: np.ndarray,
                   axes: dict[int, np.ndarray], duration: float, *, steps: int = 12, settle: float = 0.3) -> None:
    """Move ``site`` along a straight line to ``target`` (IK at each waypoint, chained)."""
    joints = robot_model.ARM_JOINTS[side]
    qpos = sim.data.qpos.copy()
    start = sim.data.site(site).xpos.copy()
    adr = [sim.model.jnt_qposadr[sim.model.joint(j).id] for j in joints]
    rows = [qpos[adr].copy()]
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        q, perr, aerr = solve_ik(sim.model, qpos, site, joints, start + s * (target - start), axes)
        assert perr < 3e-3 and aerr < 3e-2, f"IK failed for {site} on the way to {target}: {perr:.4f} m, {aerr:.3f} rad"
        qpos[adr] = q
        rows.append(q)
    times = np.linspace(0.0, within_limits(joints, np.array(rows), duration), steps + 1)
    robot.start_trajectory(JointTrajectory(joints, times, np.array(rows)))
    run_until_done(robot, duration + 5.0)
    robot.advance(settle)


def site_targets(sim: Simulation, site: str, side: str, pos: np.ndarray, axes: dict[int, np.ndarray]) -> dict[str, float]:
    """Arm joint values putting ``site`` at ``pos`` (IK from the current state); asserts success."""
    joints = robot_model.ARM_JOINTS[side]
    q, perr, aerr = solve_ik(sim.model, sim.data.qpos.copy(), site, joints, pos, axes)
    assert perr < 2e-3 and aerr < 2e-2, f"IK failed for {site} at {pos}: {perr:.4f} m, {aerr:.3f} rad"
    return dict(zip(joints, q))


_YAW_PI = np.array([[-1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]])  # object frames face the robot (-x odom)
POINT_AXES = {2: np.array([1.0, 0.0, 0.0])}  # fingertip pushes along +x odom
PALM_DOWN = {2: np.array([0.0, 0.0, -1.0]), 0: np.array([1.0, 0.0, 0.0])}  # palm down, fingers forward


def button_front(oracle) -> np.ndarray:
    """The true button's front centre in odom (ground truth: tests only)."""
    from flight.robot.sim import restraint as R

    rest = oracle.object_pose("restraint")
    return rest.position + _YAW_PI @ np.array([R.HOUSING_HALF[0] + R.BUTTON_PROUD, 0.0, R.BUTTON_Z])


def press(robot: MujocoRobot, sim: Simulation, target: np.ndarray, depth: float = 0.010) -> float:
    """POINT the right index at ``target`` and push ``depth`` beyond it; returns the peak fingertip force."""
    from flight.robot.interface import HandPreset

    robot.set_hand("right", HandPreset.POINT)
    robot.advance(0.5)
    move(robot, site_targets(sim, "r_point", "right", target - np.array([0.06, 0, 0]), POINT_AXES), 1.5)
    cartesian_move(robot, sim, "r_point", "right", target + np.array([depth, 0, 0]), POINT_AXES, 0.8, settle=0.0)
    peak = 0.0
    for _ in range(10):
        robot.advance(0.05)
        peak = max(peak, robot.touch("right")["index"])
    cartesian_move(robot, sim, "r_point", "right", target - np.array([0.08, 0, 0]), POINT_AXES, 0.8, settle=1.0)
    return peak


def handle_bar(oracle) -> np.ndarray:
    from flight.robot.sim import world as W

    ctb = oracle.object_pose("ctb")
    return ctb.position + _YAW_PI @ np.array([W.FRONT_HANDLE[0], 0.0, W.FRONT_HANDLE[1]])
