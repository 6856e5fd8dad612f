"""Lowering a held bag until the shelf takes its weight (`lower_until_rest`) on the simulated
robot: the wrist's load is that of a bag hanging in the hook until its lowest corner meets the
shelf, then falls as the hand goes on down. A bag that lands on the first move stays there; one
that still hangs is lowered on by steps until it rests; one that lands before a move's end
stops it there; one that never lands ends at the floor. Let go (`let_go_onto_shelf`), a bag
that falls clear leaves the hand where it opened; one resting on the open fingers is followed
down, one leaning on fingers caught in its handle is left by the hand rising, until the hand
is free, never further than the Task's drop or lift."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.robot.interface import HandPreset, Wrench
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


def _rig_with_bag_on_the_fingers(load_n: float, clear_down_m: float = 1.0,
                                 clear_up_m: float = 1.0) -> tuple[TaskRig, float, list[HandPreset]]:
    """The hand at the rack with a bag of ``load_n`` on it (negative: leaning on fingers caught
    in its handle, the wrist pushed up) until the palm has gone ``clear_down_m`` below, or
    ``clear_up_m`` above, where it starts (then the bag lies on its bottom and the hand is
    free). Returns the rig, the palm's start height and the hand presets commanded."""
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    rig = TaskRig(f)
    robot = f.robot
    z0 = float(f.planner.site_pose("right", robot.joint_state()).position[2])
    real, set_hand = robot.wrist_wrench, robot.set_hand
    presets: list[HandPreset] = []

    def bag(side: str) -> Wrench:
        w = real(side)
        down = z0 - float(f.planner.site_pose("right", robot.joint_state()).position[2])
        on = down < clear_down_m and -down < clear_up_m
        return Wrench(np.asarray(w.force) + [0.0, 0.0, load_n if on else 0.0], w.torque, w.stamp)

    def told(side: str, preset: HandPreset, effort: float = 1.0) -> None:
        presets.append(preset)
        set_hand(side, preset, effort)

    robot.wrist_wrench = bag  # type: ignore[method-assign]
    robot.set_hand = told  # type: ignore[method-assign]
    return rig, z0, presets


def _let_go(rig: TaskRig, max_m: float = 0.08) -> dict:
    params = {"holding": "ctb", "step_m": 0.02, "max_drop_m": max_m, "max_lift_m": max_m}
    outcome, events = rig.run(("release", "let_go_onto_shelf", params), max_s=120.0)
    assert outcome == "succeeded", events
    return payload(events, "release", "done")


def _down(rig: TaskRig, z0: float) -> float:
    return z0 - float(rig.world.planner.site_pose("right", rig.world.robot.joint_state()).position[2])


def test_a_bag_that_falls_clear_as_the_hand_opens_leaves_the_hand_where_it_opened() -> None:
    rig, z0, presets = _rig_with_bag_on_the_fingers(40.0, clear_down_m=0.0)
    done = _let_go(rig)
    assert presets == [HandPreset.OPEN]
    assert done["free"] is True and done["moves_down"] == 0 and done["moves_up"] == 0, done
    assert abs(_down(rig, z0)) < 0.003


def test_a_bag_resting_on_the_open_fingers_is_followed_down_until_the_wrist_is_light() -> None:
    # it lies on its bottom once the hand is 3 cm down: the second 2 cm step stops there
    rig, z0, presets = _rig_with_bag_on_the_fingers(40.0, clear_down_m=0.03)
    done = _let_go(rig)
    assert presets and set(presets) == {HandPreset.OPEN}, presets  # it never closes on the bag again
    assert done["free"] is True and done["moves_down"] == 2 and done["moves_up"] == 0, done
    assert 0.03 <= _down(rig, z0) <= 0.037, done


def test_a_bag_leaning_on_fingers_caught_in_its_handle_is_left_by_the_hand_rising() -> None:
    # the wrist pushed up until the hand has risen 3 cm: the fingers are out of the handle's gap
    rig, z0, presets = _rig_with_bag_on_the_fingers(-40.0, clear_up_m=0.03)
    done = _let_go(rig)
    assert set(presets) == {HandPreset.OPEN}, presets
    assert done["free"] is True and done["moves_up"] == 2 and done["moves_down"] == 0, done
    assert 0.03 <= -_down(rig, z0) <= 0.037, done


def test_a_bag_that_stays_on_the_fingers_is_followed_no_further_than_the_drop() -> None:
    rig, z0, _ = _rig_with_bag_on_the_fingers(40.0)
    done = _let_go(rig, max_m=0.05)
    assert done["free"] is False and done["moves_down"] == 3, done  # 2, 2, then the 1 cm left
    assert _down(rig, z0) == pytest.approx(0.05, abs=0.006)
    assert done["weight_n"] == pytest.approx(40.0, abs=2.0)
