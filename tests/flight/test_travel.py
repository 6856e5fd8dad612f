"""travel_to_slot on the simulated robot in the real TaskForce engine: the base goes along its
planned route within the carriage's limits; a held bag with no template, or a standing place
where the held bag would be in the rack, fails before anything moves, with its reason."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flight.geometry import pose_from_rpy_deg
from flight.robot.description import limit
from flight.slots import load_slots
from flight.stations import load_stations
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture

BASE = ("carriage_x", "carriage_y", "carriage_yaw")


@pytest.fixture(scope="module")
def world() -> PlanningWorldFixture:
    return PlanningWorldFixture()


def _rig(world: PlanningWorldFixture) -> TaskRig:
    rig = TaskRig(world)
    rig.services.stations, rig.services.slots = load_stations(), load_slots()
    return rig


def _travel(**params: object) -> tuple[str, str, dict]:
    base = {"station": "carry_look_labels", "template": "ctb", "waypoint_set": "stow_front_handle_right",
            "waypoint": "carry", "max_move_m": 4.0}
    return ("go", "travel_to_slot", {**base, **params})


def test_the_base_goes_along_its_route_within_the_carriages_limits(world: PlanningWorldFixture) -> None:
    rig = _rig(world)
    state = world.robot.joint_state()
    start = np.array([state.get(n) for n in BASE])
    peak = {n: 0.0 for n in BASE}

    def watch(_: list) -> None:
        s = world.robot.joint_state()
        for n in BASE:
            peak[n] = max(peak[n], abs(float(s.velocity[s.names.index(n)])))

    # 0.6 m ahead of where it stands, turned 5 deg: the standing place 1.25 m out of lower-middle
    stand_off = [1.85 - start[0] - 0.6, -start[1], 180.0 + 5.0]
    outcome, events = rig.run(_travel(slot="lower-middle", stand_off=stand_off, holding=""), max_s=60.0, on_tick=watch)
    assert outcome == "succeeded", [(e.source, e.name, e.payload) for e in events][-3:]
    end = world.robot.joint_state()
    assert np.allclose([end.get(n) for n in BASE], [start[0] + 0.6, start[1], math.radians(5.0)], atol=0.01)
    # the ARGOS-like base's limits: 0.1 m/s, 10 deg/s (measured on the joints, a little over a
    # command's 0.9 of them)
    assert 0.03 < peak["carriage_x"] <= 0.1 and peak["carriage_x"] <= 1.05 * limit("carriage_x").command_speed, peak
    assert 0.001 < peak["carriage_yaw"] <= math.radians(10.0), peak
    assert "peak_force_n" in payload(events, "go", "done")


def test_a_held_bag_without_a_template_or_that_would_enter_the_rack_fails_before_moving(world: PlanningWorldFixture) -> None:
    rig = _rig(world)
    world.robot.advance(1.0)  # still, wherever an earlier test left it
    before = world.robot.joint_state()
    outcome, events = rig.run(_travel(slot="rack2-lower-middle", stand_off=[1.0, -0.25, 180.0], holding="ctb"))
    assert outcome == "failed" and payload(events, "go", "failed")["reason"] == "no_template"
    # the bag hanging 0.6 m ahead of the base: stood 0.5 m out of rack two's bay it is in the ledge
    x, y = before.get("carriage_x"), before.get("carriage_y")
    world.scene.on_upsert(SimpleNamespace(object="ctb", template="ctb", stamp=0.0,
                                          pose=pose_from_rpy_deg([x + 0.6, y, 1.0], [0, 0, 0])))
    try:
        outcome, events = rig.run(_travel(slot="rack2-lower-middle", stand_off=[0.5, -0.25, 180.0], holding="ctb"))
    finally:
        world.scene.on_remove("ctb")
    failed = payload(events, "go", "failed")
    assert outcome == "failed" and failed["reason"] == "no_route", failed
    assert "scene/ctb" in failed["detail"] and "map/rack2/" in failed["detail"], failed
    after = world.robot.joint_state()
    assert np.allclose([after.get(n) for n in BASE], [before.get(n) for n in BASE], atol=1e-3)  # nothing moved
