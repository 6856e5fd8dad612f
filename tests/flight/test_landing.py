"""Lowering a held bag until the shelf takes its weight (`lower_until_rest`) on the simulated
robot: the wrist's load is that of a bag hanging in the hook until its lowest corner meets the
shelf, then falls as the hand goes on down. A bag that lands on the first move stays there; one
that still hangs is lowered on by steps until it rests; one that lands before a move's end
stops it there; one that never lands ends at the floor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.robot.interface import Wrench
from flight.slots import load_slots
from flight.task_library.landing import rests
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture

SLOTS = load_slots(Path(__file__).resolve().parents[2] / "ops" / "map.yaml")
SLOT = "lower-middle"
HANGING_N = 60.0


def _rig_with_bag() -> tuple[TaskRig, float, float, dict[str, float]]:
    """The hand at the rack and a bag of HANGING_N on the wrist whose corner meets the shelf
    with the palm ``bag["land"]`` over it: below that the shelf takes 4 N per mm the hand goes
    down. Returns the rig, the palm's height over the shelf now, the shelf's z and ``bag``."""
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    rig = TaskRig(f)
    rig.services.slots = dict(SLOTS)
    robot = f.robot
    shelf_z = float(SLOTS[SLOT].position[2])
    real = robot.wrist_wrench
    landing = {"land": -1.0}

    def bag(side: str) -> Wrench:
        w = real(side)
        over = float(f.planner.site_pose("right", robot.joint_state()).position[2]) - shelf_z
        load = max(0.0, HANGING_N - 4000.0 * max(0.0, landing["land"] - over))
        return Wrench(np.asarray(w.force) + [0.0, 0.0, load], w.torque, w.stamp)

    robot.wrist_wrench = bag  # type: ignore[method-assign]
    over = float(f.planner.site_pose("right", robot.joint_state()).position[2]) - shelf_z
    return rig, over, shelf_z, landing


def _lower(rig: TaskRig, height_m: float, floor_m: float) -> dict:
    params = {"slot": SLOT, "holding": "ctb", "height_m": height_m, "floor_m": floor_m, "step_m": 0.02, "share": 0.25}
    outcome, events = rig.run(("lower", "lower_until_rest", params), max_s=120.0)
    assert outcome == "succeeded", events
    return payload(events, "lower", "done")


def _over(rig: TaskRig, shelf_z: float) -> float:
    return float(rig.world.planner.site_pose("right", rig.world.robot.joint_state()).position[2]) - shelf_z


def test_the_first_move_presses_a_bag_onto_its_corner_a_later_step_stops_where_it_lands() -> None:
    # a single CTB's corner meets the shelf 1 cm before the first move's end: the move goes on
    # (pressed onto its corner the bag turns towards its bottom); a half CTB's meets it 1 cm into
    # a later 3 cm step, which stops there, not pressing it further
    rig, over, shelf_z, bag = _rig_with_bag()
    first = over - 0.04
    bag["land"] = first + 0.01
    done = _lower(rig, first, first - 0.12)
    assert done["rests"] is True and done["moves"] == 1 and done["stopped"] == 0, done
    assert _over(rig, shelf_z) == pytest.approx(first, abs=0.006)
    assert done["hanging_n"] == pytest.approx(HANGING_N, abs=2.0)  # read before the first move
    rig, over, shelf_z, bag = _rig_with_bag()
    first = over - 0.04
    land = bag["land"] = first - 0.07  # in the third 3 cm step
    params = {"slot": SLOT, "holding": "ctb", "height_m": first, "floor_m": first - 0.12, "step_m": 0.03, "share": 0.25}
    outcome, events = rig.run(("lower", "lower_until_rest", params), max_s=120.0)
    done = payload(events, "lower", "done")
    assert done["rests"] is True and done["moves"] == 4 and done["stopped"] == 1, done
    assert land - 0.012 <= _over(rig, shelf_z) <= land - 0.002, done


def test_a_bag_that_never_lands_ends_at_the_floor_height_not_lower() -> None:
    rig, over, shelf_z, _ = _rig_with_bag()  # the bag never meets the shelf
    first = over - 0.03
    params = {"slot": SLOT, "holding": "ctb", "height_m": first, "floor_m": first - 0.07, "step_m": 0.04, "share": 0.25}
    outcome, events = rig.run(("lower", "lower_until_rest", params), max_s=120.0)
    done = payload(events, "lower", "done")
    assert done["rests"] is False and done["moves"] == 3, done  # 4 cm, then the 3 cm left to the floor height
    assert _over(rig, shelf_z) == pytest.approx(first - 0.07, abs=0.01)


def test_a_share_of_the_weight_taken_is_rest_less_is_not() -> None:
    assert rests(60.0, 45.0, 0.25) and not rests(60.0, 46.0, 0.25) and not rests(60.0, 60.0, 0.25)
