"""The base's route between racks: free against the map's boxes with the held bag carried along
(its template moves with the base), straight where that is free, planned around where it is not,
refused naming what is in the way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.geometry import pose_from_rpy_deg
from flight.planning.base_route import BASE_JOINTS, CarryChecker, plan_base_route
from flight.planning.trajectory import resample
from flight.planning.world import PlanningWorld, load_map
from flight.robot.interface import JointState
from flight.robot.sim import model as robot_model
from tests.planning.conftest import place
from tests.planning.flight_world import OPS, station_joints

HELD_AHEAD = (0.6, 0.0, 1.0)  # the bag hanging in the hand, in the base's floor frame


@pytest.fixture(scope="module")
def world() -> PlanningWorld:
    return PlanningWorld(robot_model.robot_mjcf(), load_map(OPS / "map.yaml"), PlanningScene(TemplateLibrary()))


def _at(world: PlanningWorld, x: float, y: float, yaw: float, *, held: bool = True) -> JointState:
    """The robot in its carry posture at (x, y, yaw), the bag (if ``held``) hanging ahead of it."""
    joints = {**station_joints("carry_clear"), **station_joints("rack_front"), "carriage_x": x, "carriage_y": y,
              "carriage_yaw": yaw}
    for name in list(world.scene.instances()):
        world.scene.on_remove(type("Msg", (), {"object": name})())
    if held:
        c, s = math.cos(yaw), math.sin(yaw)
        ax, ay, az = HELD_AHEAD
        place(world.scene, "ctb", "ctb", pose_from_rpy_deg([x + c * ax - s * ay, y + s * ax + c * ay, az],
                                                          [0, 0, math.degrees(yaw)]))
    names = tuple(joints)
    return JointState(names, np.array([joints[n] for n in names]), np.zeros(len(names)), np.zeros(len(names)), 0.0)


def _goal(x: float, y: float, yaw: float) -> dict[str, float]:
    return dict(zip(BASE_JOINTS, (x, y, yaw)))


def test_from_rack_one_to_rack_two_the_route_is_straight_and_the_bag_goes_with_the_base(world: PlanningWorld) -> None:
    start = _at(world, 0.55, 0.25, 0.0)
    route, why = plan_base_route(world, start, _goal(-0.05, -1.45, -math.pi / 2), held="ctb")
    assert route is not None, why
    assert len(route) == 2 and np.allclose(route[-1], [-0.05, -1.45, -math.pi / 2])
    checker = CarryChecker(world, "ctb", clearance=world.margin)
    assert all(checker.valid(q) for q in resample(route, 0.02))
    # at the end the bag hangs ahead of the base turned to face rack two (the -y way)
    checker.valid(route[-1])
    bag = checker.data.mocap_pos[world.model.body("scene/ctb").mocapid[0]]
    assert np.allclose(bag, [-0.05, -1.45 - 0.6, 1.0], atol=1e-6), bag


def test_a_goal_that_puts_the_held_bag_into_the_rack_is_refused_naming_the_bag_and_the_box(world: PlanningWorld) -> None:
    # 0.55 m from rack two's front: the base is clear, the bag hanging ahead is in the shelf's ledge
    goal = _goal(-0.3, -2.45 + 0.55, -math.pi / 2)
    route, why = plan_base_route(world, _at(world, 0.55, 0.25, 0.0), goal, held="ctb")
    assert route is None and "would not be clear at the goal" in why and "scene/ctb" in why and "map/rack2/" in why, why
    route, why = plan_base_route(world, _at(world, 0.55, 0.25, 0.0, held=False), goal)
    assert route is not None, why


def test_a_straight_route_through_the_rack_is_planned_around(world: PlanningWorld) -> None:
    # along rack two's front, the bag ahead of the base would sweep its ledge: the route backs off
    start = _at(world, -2.0, -1.6, -math.pi / 2)
    goal = _goal(1.35, -1.6, -math.pi / 2)
    world.sync()
    world.set_state(start)
    checker = CarryChecker(world, "ctb", clearance=world.margin)
    ok, _ = checker.check_path(np.array([[-2.0, -1.6, -math.pi / 2], [1.35, -1.6, -math.pi / 2]]), max_step=0.02,
                               clearance=world.margin)
    assert not ok
    route, why = plan_base_route(world, start, goal, held="ctb")
    assert route is not None, why
    assert len(route) > 2 and max(route[:, 1]) > -1.6 + 0.05, route  # it went round, away from the rack
    assert all(checker.valid(q) for q in resample(route, 0.02))
