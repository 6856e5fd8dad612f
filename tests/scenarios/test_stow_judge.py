"""The stow judge (stow-ctb, transfer-ctb) on synthetic truth: the whole bag inside the bay of
the slot it was to go to, on that bay's shelf on its bottom, out of the hand, never on the floor; and a
scenario whose world fills that slot is refused, naming the file and the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenarios.judge import TruthWatch, judge, stow_conditions
from scenarios.mission_params import TASK_FILES, target_slot
from scenarios.run import default_world
from scenarios.scenario_file import ScenarioError, load_scenario, parse_scenario, trial_params, trial_world

STOWED = {"t": 400.0, "mission_started": 10.0, "estop": False, "estop_reasons": [], "bag_bay": "lower-right",
          "bag_on_shelf": True, "bag_in_hand": False, "bag_on_floor": False, "bag_dropped": False,
          "objects": {"ctb": {"position": [2.2, -0.87, 1.21], "quaternion": [0.0, 0.0, 0.0, 1.0]}}}  # w x y z: turned 180
ON_ITS_BACK = {"ctb": {"position": [2.2, -0.87, 1.125], "quaternion": [0.01358, 0.70698, -0.01358, 0.70697]}}


def _judge(truth: dict, slot: str = "lower-right", **kw) -> tuple[str, str | None]:
    v = judge(truth, help_requests=kw.pop("help_requests", 0), time_limit_s=kw.pop("limit", 600.0),
              conditions=lambda t: stow_conditions(t, slot), **kw)
    return v.outcome, v.failure_reason


def test_a_bag_resting_in_its_slots_bay_out_of_the_hand_is_stowed() -> None:
    assert stow_conditions(STOWED, "lower-right") is None
    assert _judge(STOWED) == ("success", None)
    assert _judge(STOWED, help_requests=1)[0] == "success_with_help"
    # the task time counts from the stow's own start on board when it is given (after a setup)
    assert judge(STOWED, help_requests=0, time_limit_s=100.0, conditions=lambda t: stow_conditions(t, "lower-right"),
                 started=320.0).task_time_s == 80.0
    assert _judge(STOWED, limit=300.0)[0] == "failed"


@pytest.mark.parametrize(("changes", "words"), [
    ({"bag_bay": "lower-middle"}, "not inside the bay of lower-right (it is in lower-middle)"),
    ({"bag_bay": None}, "in no bay"),
    ({"bag_bay": "rack2-lower-right"}, "(it is in rack2-lower-right)"),  # the right bay of the wrong rack
    ({"bag_on_shelf": False}, "not resting on lower-right's shelf"),
    ({"bag_in_hand": True}, "still in the robot's hand"),
    ({"bag_dropped": True, "bag_on_floor": False}, "on the floor"),  # it fell once, even if put back
    ({"bag_on_robot": True, "bag_dropped": True, "bag_bay": None}, "it lies on the robot"),
    ({"estop": True, "estop_reasons": ["wrist overload"]}, "e-stop: wrist overload"),
    ({"objects": ON_ITS_BACK}, "tilted 90 deg (on its back or side)"),  # as a stow that let the bag fall back left it
    ({"objects": {}}, "no pose of the bag"),
])
def test_each_condition_of_a_stow_fails_with_its_reason(changes: dict, words: str) -> None:
    outcome, reason = _judge({**STOWED, **changes})
    assert outcome == "failed" and words in (reason or ""), reason


def test_the_truth_watch_times_the_stow_by_its_own_conditions(tmp_path: Path) -> None:
    import json
    path = tmp_path / "truth.json"
    watch = TruthWatch(path, conditions=lambda t: stow_conditions(t, "lower-right"))
    path.write_text(json.dumps({**STOWED, "t": 50.0, "bag_bay": "lower-middle", "bag_in_hand": True}))
    watch.poll()
    assert watch.success_at is None  # the bag still in its first slot (remove-ctb's success is not a stow's)
    path.write_text(json.dumps({**STOWED, "t": 390.5}))
    watch.poll()
    assert watch.success_at == 390.5


def test_a_world_that_fills_the_stows_slot_is_refused_naming_the_field() -> None:
    section = {"mission": "stow-ctb", "params": {"slot": "lower-right"}}
    boxed = parse_scenario({**section, "world": {"others": {"lower-right": "box"}}}, source="x.yaml")
    with pytest.raises(ScenarioError, match=r"x.yaml: world.others.lower-right: is 'box'.*\(params.slot\) and must be "
                                            r"empty \(drawn for seed 3\)"):
        trial_params(boxed, 3, trial_world(boxed, 3))
    nominal = parse_scenario({**section, "params": {"slot": "lower-middle"}}, source="x.yaml")
    with pytest.raises(ScenarioError, match=r"world.bag.slot: is lower-middle.*must start elsewhere"):
        trial_params(nominal, 3, None)  # the nominal world's bag is in lower-middle
    assert trial_params(parse_scenario(section, source="x.yaml"), 3, None) == {"slot": "lower-right"}


def test_a_stow_scenario_names_its_slot_and_every_trial_leaves_it_free() -> None:
    base = {"mission": "transfer-ctb", "trials": 3}
    # without params, the task's own file's (from the world's bag slot to rack two's lower-middle)
    assert trial_params(parse_scenario(base, source="s.yaml"), 4, {"bag": {"slot": "lower-left"}}) == {
        "from": "lower-left", "to": "rack2-lower-middle"}
    with pytest.raises(ScenarioError, match=r"s.yaml: params.to: names lower-left, as params.from does"):
        parse_scenario({**base, "params": {"from": "lower-left", "to": "lower-left"}}, source="s.yaml")
    filled = parse_scenario({**base, "params": {"to": "lower-right"}, "world": {"others": {"choice": ["box"]}}},
                            source="s.yaml")
    with pytest.raises(ScenarioError, match=r"world.others.lower-right: is 'box'.*\(drawn for seed 4\)"):
        trial_params(filled, 4, trial_world(filled, 4))
    # a slot of the second rack is refused the same way when the world fills it
    second = parse_scenario({**base, "world": {"others": {"rack2-lower-middle": "single"}}}, source="s.yaml")
    with pytest.raises(ScenarioError, match=r"world.others.rack2-lower-middle: is 'single': rack2-lower-middle is "
                                            r"where the bag is to be stowed \(params.to\) and must be empty"):
        trial_params(second, 4, trial_world(second, 4))
    for mission, expected in (("stow-ctb", "lower-right"), ("transfer-ctb", "rack2-lower-middle")):
        scenario = load_scenario(TASK_FILES[mission])
        assert default_world(mission, 1) == trial_world(scenario, 1)  # what `scenarios run` draws
        racks_filled = set()
        for seed in range(2, 12):
            world = trial_world(scenario, seed)
            target = target_slot(mission, trial_params(scenario, seed, world))
            assert target == expected
            assert world["others"][target] == "empty" and world["bag"]["slot"] != target
            racks_filled |= {s.split("-")[0] for s, kind in world["others"].items() if kind != "empty"}
        if mission == "transfer-ctb":  # the second rack's other slots hold things too, as the first's
            assert "rack2" in racks_filled and world["rack2"] != {"dx_m": 0.0, "dy_m": 0.0, "yaw_deg": 0.0}


def test_the_stow_commands_name_the_bags_slot_and_the_target() -> None:
    world = {"bag": {"slot": "lower-left"}, "others": {"upper-left": "empty"}}
    transfer = load_scenario(TASK_FILES["transfer-ctb"])
    args = trial_params(transfer, 1, world)
    assert args == {"from": "lower-left", "to": "rack2-lower-middle"}
    assert target_slot("transfer-ctb", args) == "rack2-lower-middle"
    args = trial_params(parse_scenario({"mission": "stow-ctb", "params": {"slot": "upper-left"}}), 1, world)
    assert args == {"slot": "upper-left"} and target_slot("stow-ctb", args) == "upper-left"
    assert target_slot("stow-ctb", {}) == "lower-right"  # the Block's default
    remove = load_scenario(TASK_FILES["remove-ctb"])
    assert trial_params(remove, 1, world) == {"slot": "lower-left"} and target_slot("remove-ctb", {}) is None
