"""Standing places relative to the bag the robot sees: shifted or turned, the relation holds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.geometry import compose, inverse, pose_from
from flight.robot.interface import Pose
from flight.tasks.standing import base_pose_near, heading_of, turned_to

STAND_OFF = (0.825, -0.25, 180.0)  # the mission's: 0.825 m out of the bag's front, 0.25 m to its left


def _bag(x: float, y: float, yaw_deg: float) -> Pose:
    # the bag's +x points out of its front face, towards the robot (-x odom at yaw 0)
    return pose_from([x, y, 1.21], Rotation.from_euler("z", 180.0 + yaw_deg, degrees=True))


@pytest.mark.parametrize("dx,dy,dyaw", [(0, 0, 0), (0.03, -0.05, 8.0), (-0.03, 0.05, -8.0), (0.0, 0.87, 3.0)])
def test_the_bag_sits_where_the_stand_off_says_in_the_base_frame(dx: float, dy: float, dyaw: float) -> None:
    bag = _bag(2.175 + dx, dy, dyaw)
    joints = base_pose_near(bag, STAND_OFF)
    base = pose_from([joints["carriage_x"], joints["carriage_y"], 0.0], Rotation.from_euler("z", joints["carriage_yaw"]))
    bag_in_base = compose(inverse(base), bag)
    # seen from the base, every bag is where the nominal one is: 0.825 m ahead, 0.25 m right, facing it
    assert bag_in_base.position[:2] == pytest.approx([0.825, -0.25], abs=1e-9)
    yaw = Rotation.from_quat(np.roll(bag_in_base.quaternion, -1)).as_euler("xyz")[2]
    assert abs(math.remainder(yaw - math.pi, 2 * math.pi)) < 1e-9


def test_the_nominal_bag_gives_todays_standing_place() -> None:
    joints = base_pose_near(_bag(2.175, 0.0, 0.0), STAND_OFF)
    assert [joints["carriage_x"], joints["carriage_y"], joints["carriage_yaw"]] == pytest.approx([1.35, 0.25, 0.0])


def test_an_object_on_its_side_has_no_standing_place() -> None:
    lying = pose_from([2.0, 0.0, 1.0], Rotation.from_euler("y", 80, degrees=True))
    with pytest.raises(ValueError, match="off the floor plane"):
        base_pose_near(lying, STAND_OFF)


@pytest.mark.parametrize("dyaw", [6.2, -8.0, 0.0])
def test_a_turned_bag_is_squared_to_its_slot_about_the_hooked_bar(dyaw: float) -> None:
    # the carry's standing place is the one by the bag turned about its front bar to face the
    # way its slot does: the base, the arm held, turns the bag with it; the bar stays put
    bag = _bag(2.175, 0.87, dyaw)
    bar = [0.17, 0.0]
    squared = turned_to(bag, math.pi, bar)
    assert abs(math.remainder(heading_of(squared) - math.pi, 2 * math.pi)) < 1e-9
    bar_before = compose(bag, pose_from([*bar, 0.0], Rotation.identity())).position
    bar_after = compose(squared, pose_from([*bar, 0.0], Rotation.identity())).position
    assert bar_after == pytest.approx(bar_before, abs=1e-9)
    # the centre moved on the circle about the bar (a turned bag's does; a square one's not)
    moved = float(np.linalg.norm(squared.position - bag.position))
    assert moved == pytest.approx(2 * 0.17 * abs(math.sin(math.radians(dyaw) / 2)), abs=1e-9)
    # the base placed by the squared bag holds it, as planned, squared to the slot
    joints = base_pose_near(squared, STAND_OFF)
    assert joints["carriage_yaw"] == pytest.approx(0.0, abs=1e-9)
