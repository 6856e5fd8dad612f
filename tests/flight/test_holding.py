"""Whether the hand holds the bag, by the wrist and the fingers: the mission's own steps press,
hook, pull and carry the (lightest, 1.8 kg) bag; carried, the wrist holds its weight over the
tare taken before the grasp; torn out of the hook and dropped, the bag also "moved", but the
wrist reads no weight and the fingers close on nothing: the check refuses."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from flight.control.checks import WristTare
from flight.task_library import MISSION_FILE
from flight.task_library.holding import fingers_on
from tests.flight.task_rig import HOOK_STEPS, TaskRig, payload, rig_at_rack

STEPS = (*HOOK_STEPS, ("on_the_shelf", "verify_held", {"side": "right", "min_weight_n": 8.0}))
PULL_AND_CARRY = (
    ("pull", "pull_near_object", {"station": "pull_out", "object": "ctb", "reference_step": "grasp",
                                  "stand_off": [1.275, -0.25, 180.0], "template": "ctb",
                                  "waypoint_set": "front_handle_right"}),
    ("gripped", "verify_held", {"side": "right"}),
    ("carry", "move_near_object", {"station": "carry_clear", "object": "ctb", "reference_step": "grasp",
                                   "stand_off": [1.625, -0.25, 180.0]}),
)
BAG_N = 1.8 * 9.81


@pytest.fixture(scope="module")
def rig() -> TaskRig:
    """The bag hooked on the shelf, the held check run there: (rig, its failure payload)."""
    rig = rig_at_rack()
    outcome, events = rig.run(*STEPS)
    assert outcome == "failed", events  # the shelf carries the bag: no weight on the wrist yet
    rig.on_the_shelf = payload(events, "on_the_shelf", "failed")  # type: ignore[attr-defined]
    outcome, events = rig.run(*PULL_AND_CARRY)
    assert outcome == "succeeded", events
    rig.gripped = payload(events, "gripped", "done")  # type: ignore[attr-defined]
    return rig


def _held(rig: TaskRig) -> tuple[str | None, dict]:
    outcome, events = rig.run(("held", "verify_held", {"side": "right", "min_weight_n": 8.0}))
    return outcome, payload(events, "held", "done" if outcome == "succeeded" else "failed")


def test_the_tare_is_the_free_hand(rig: TaskRig) -> None:
    tare = rig.services.tares["right"]
    assert np.linalg.norm(tare.force) < 1.0 and tare.noise < 0.5, tare


def test_a_hooked_bag_on_the_shelf_is_gripped_but_not_carried(rig: TaskRig) -> None:
    shelf = rig.on_the_shelf  # type: ignore[attr-defined]
    assert shelf["reason"] == "not_held" and "the wrist carries" in shelf["detail"] and shelf["weight_n"] < 8.0, shelf
    assert len(shelf["fingers_on"]) >= 2, shelf  # the grip itself was there
    assert len(rig.gripped["fingers_on"]) >= 2, rig.gripped  # type: ignore[attr-defined]  # after the pull too


def test_a_carried_bag_weighs_on_the_wrist_over_its_tare(rig: TaskRig) -> None:
    assert rig.world.oracle.bag_in_hand()
    outcome, held = _held(rig)
    assert outcome == "succeeded" and held["tare"] == "wrist", held
    assert held["weight_n"] == pytest.approx(BAG_N, rel=0.15), held
    # measured from the tare: a tare 10 N higher leaves 10 N less of the bag
    free = rig.services.tares["right"]
    try:
        rig.services.tares["right"] = WristTare(free.force + np.array([0.0, 0.0, 10.0]), free.noise, free.stamp,
                                               free.torque)
        outcome, less = _held(rig)
        assert outcome == "failed" and less["weight_n"] == pytest.approx(held["weight_n"] - 10.0, abs=1.0), less
    finally:
        rig.services.tares["right"] = free


def test_a_dropped_bag_is_not_held(rig: TaskRig) -> None:
    world = rig.world
    bag = world.sim.world.body("ctb")
    world.sim.data.xfrc_applied[bag, 2] = -1000.0  # torn out of the hook (it holds 400 N)
    try:
        world.robot.advance(1.0)
    finally:
        world.sim.data.xfrc_applied[bag, 2] = 0.0
    world.robot.advance(1.0)
    assert world.oracle.bag_on_floor() and not world.oracle.bag_in_hand()
    outcome, dropped = _held(rig)
    assert outcome == "failed" and dropped["reason"] == "not_held", dropped
    assert abs(dropped["weight_n"]) < 3.0 and dropped["fingers_on"] == [], dropped
    assert "the wrist carries" in dropped["detail"] and "fingers strain on something" in dropped["detail"], dropped


def test_the_missions_grasp_check_wants_the_index_and_middle_on_the_bar(rig: TaskRig) -> None:
    """A hook from above closed off the end of the bar, only the ring and little on it (measured
    in the simulator, a single CTB drawn out of an upper bay), let the bag drop on the carry: the
    mission's grasp check refuses it and passes the hook over the bar's middle (this rig's)."""
    check = yaml.safe_load(MISSION_FILE.read_text())["children"]["grasp_handle"]["params"]["check_params"]
    need, min_strain = check["min_fingers"], 0.1  # verify_held's default strain

    def passes(strain: dict[str, float]) -> bool:
        return len(fingers_on({f: strain[f] for f in check["fingers"]}, min_strain)) >= need

    ring_and_little = {"index": 0.02, "middle": 0.09, "ring": 0.38, "little": 0.28}
    assert not passes(ring_and_little)
    assert len(fingers_on(ring_and_little, min_strain)) >= 2  # two fingers on: a count of any two would pass it
    assert passes(rig.gripped["strain_nm"]), rig.gripped  # type: ignore[attr-defined]
