"""A draw from below stops when the robot sees room for the next grasp's hand, not at a fixed
length: a single CTB on the lower shelf under a low top (a map box 8 mm over its handle, as the
rack's top is over an upper bay), seen (on the flight bus, as perception's poses come) to follow
the base out as a hooked bag does."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from flight.geometry import pose_from_rpy_deg
from flight.perception.messages import ObjectPose, object_pose_topic
from flight.robot.interface import Pose
from flight.planning.world import MapBox
from flight.robot.joints import CARRIAGE_JOINTS
from flight.stations import load_stations
from flight.task_library import MISSION_FILE
from flight.task_library.headroom import region_blocked
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture

LOW_TOP = MapBox("low_top", np.array([0.43, 0.45, 0.005]), pose_from_rpy_deg([2.28, 0.0, 1.465], [0, 0, 0]))


def _draw(stand_off_x: float) -> tuple[str, str, dict]:
    params = dict(yaml.safe_load(MISSION_FILE.read_text())["children"]["draw_under"]["params"])
    params.pop("reference_step")  # the live template: nothing was planned in this rig
    params.update(stand_off=[stand_off_x, -0.25, 180.0], reach_top_m=0.0)
    return "draw", "draw_until_room", params


@pytest.fixture(scope="module")
def rig() -> TaskRig:
    world = PlanningWorldFixture()
    world.go_to_station()
    world.place_from_truth("ctb", "restraint")
    world.world.map_boxes.append(LOW_TOP)
    rig = TaskRig(world)
    rig.services.stations.update(load_stations())
    return rig


def _follow(rig: TaskRig, bag: Pose, lag_s: float):
    """An on_tick that puts on the bus the bag where it was plus the carriage's move since then,
    as a filtered pose runs: where the bag was ``lag_s`` before the pose's stamp."""
    x_name = CARRIAGE_JOINTS[0]
    track = [(rig.world.clock.now(), rig.world.robot.joint_state().get(x_name))]

    def on_tick(_events) -> None:
        now = rig.world.clock.now()
        track.append((now, rig.world.robot.joint_state().get(x_name)))
        times, xs = zip(*track)
        moved = float(np.interp(now - lag_s, times, xs)) - xs[0]
        rig.bus.publish(object_pose_topic("ctb"), ObjectPose("ctb", _shifted(bag, -moved), now, 8))
    return on_tick


def test_the_draw_stops_where_the_hand_has_room_and_not_before(rig: TaskRig) -> None:
    name, type_, params = _draw(1.155)
    bag = rig.world.oracle.object_pose("ctb")
    assert region_blocked(bag, params["region"], rig.world.world.map_boxes, 0.01) == ["low_top"]
    base0 = rig.world.robot.joint_state().get(CARRIAGE_JOINTS[0])
    on_tick = _follow(rig, bag, params["lag_s"])
    outcome, events = rig.run((name, type_, params), max_s=60.0, on_tick=on_tick)
    end = payload(events, "draw", "done")
    assert outcome == "succeeded" and end["room"] is True, end
    drawn = base0 - rig.world.robot.joint_state().get(CARRIAGE_JOINTS[0])
    # where the room begins, with the draw's margins: the bag drawn as far as that and a little
    margin = params["margin_m"] + params["extra_margin_m"]
    need = next(d for d in np.arange(0.0, 0.4, 0.002)
                if not region_blocked(_shifted(bag, d), params["region"], rig.world.world.map_boxes, margin))
    assert need < 0.3 and need <= drawn < need + 0.02, (need, drawn, end)
    assert end["drawn_m"] == pytest.approx(drawn, abs=0.005), end


def _shifted(pose: Pose, d: float) -> Pose:
    """``pose`` drawn ``d`` out of its bay (-x in the map)."""
    return Pose(np.asarray(pose.position) - [d, 0.0, 0.0], pose.quaternion)


def test_the_steps_after_the_draw_are_taken_from_where_it_stopped(rig: TaskRig) -> None:
    """Stepping back in to right the bag goes 8 cm in from where the base stands, along the bag's
    axis (into the bay: +x in the map), wherever the draw stopped."""
    step = dict(yaml.safe_load(MISSION_FILE.read_text())["children"]["right_under"]["params"]["execute_params"])
    step.pop("reference_step")
    assert step["from_base"] is True
    x_name, y_name = CARRIAGE_JOINTS[:2]
    before = rig.world.robot.joint_state()
    outcome, events = rig.run(("right", "move_near_object", step), max_s=30.0)
    after = rig.world.robot.joint_state()
    assert outcome == "succeeded", [(e.source, e.name, e.payload) for e in events]
    assert after.get(x_name) - before.get(x_name) == pytest.approx(-step["stand_off"][0], abs=0.005)
    assert after.get(y_name) == pytest.approx(before.get(y_name), abs=0.005)
