"""A scenario file's params: the mission Block's declared params by name, each fixed, drawn per
trial like a world value, or read from the trial's world ($world.bag.slot); refused before any
trial runs naming the file, the field and the rule; sent as each trial's --param and recorded."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from scenarios.mission_params import declared, format_param_arg, parse_param_arg
from scenarios.run import trial_setup
from scenarios.scenario_file import ScenarioError, load_scenario, parse_scenario, trial_params, trial_world
from scenarios.sweep import plan_conditions, plan_trials
from shared.errors import FieldError

BASE = {"mission": "remove-ctb", "link": "lunar", "trials": 2, "seed": 5}
LOWER = {"bag": {"slot": {"choice": ["lower-left", "lower-middle", "lower-right"]}}}


def _load(tmp_path: Path, **fields) -> object:
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump({**BASE, **fields}))
    return load_scenario(path)


def test_the_declarations_are_the_mission_blocks_own() -> None:
    remove = declared("remove-ctb")
    assert set(remove) == {"side", "slot", "search_budget_s", "two_hands"} and remove["search_budget_s"].range == (10.0, 600.0)
    assert set(declared("transfer-ctb")) == {"from", "to", "search_budget_s"}
    assert declared("ping") == {}


def test_a_fixed_param_is_sent_as_written(tmp_path: Path) -> None:
    s = _load(tmp_path, params={"slot": "upper-left", "search_budget_s": 90})
    assert [trial_params(s, seed, None) for seed in s.seeds] == [{"slot": "upper-left", "search_budget_s": 90.0}] * 2


def test_a_drawn_param_is_drawn_per_trial_within_its_range_the_same_from_the_same_seed(tmp_path: Path) -> None:
    s = _load(tmp_path, params={"search_budget_s": {"uniform": [20, 40]}, "side": {"choice": ["left", "right"]}})
    drawn = [trial_params(s, seed, None) for seed in range(40)]
    budgets = [d["search_budget_s"] for d in drawn]
    assert all(20.0 <= b <= 40.0 for b in budgets) and len(set(budgets)) == 40
    assert {d["side"] for d in drawn} == {"left", "right"}
    assert drawn == [trial_params(s, seed, None) for seed in range(40)]


def test_world_bag_slot_is_the_slot_the_trials_world_drew(tmp_path: Path) -> None:
    s = _load(tmp_path, params={"slot": "$world.bag.slot"}, world=LOWER)
    pairs = [(trial_world(s, seed)["bag"]["slot"], trial_params(s, seed, trial_world(s, seed))["slot"])
             for seed in range(12)]
    assert all(world == sent for world, sent in pairs) and len({w for w, _ in pairs}) == 3
    assert trial_params(s, 1, None) == {"slot": "lower-middle"}  # the nominal world's bag


@pytest.mark.parametrize(("params", "where", "words"), [
    ({"slots": "lower-left"}, "params.slots",
     "the remove_ctb Block declares no such param (its params: side, slot, search_budget_s, two_hands)"),
    ({"search_budget_s": 5}, "params.search_budget_s", "must be in [10, 600], got 5"),
    ({"search_budget_s": {"uniform": [100, 900]}}, "params.search_budget_s.uniform[1]", "must be in [10, 600], got 900"),
    ({"search_budget_s": "long"}, "params.search_budget_s", "must be a finite number in [10, 600], got 'long'"),
    ({"slot": 3}, "params.slot", "must be text, got 3"),
    ({"slot": "shelf-3"}, "params.slot", "must be one of lower-left, lower-middle, lower-right, upper-left, "
                                         "upper-middle, upper-right, rack2-lower-left, rack2-lower-middle, "
                                         "rack2-lower-right, rack2-upper-left, rack2-upper-middle, rack2-upper-right, "
                                         "got 'shelf-3'"),
    ({"slot": {"uniform": [1, 2]}}, "params.slot.uniform", "a named value is fixed or drawn with choice"),
    ({"slot": "$world.bag.place"}, "params.slot", "a reference is $world.<field> of the trial's world"),
    ({"slot": "$bag.slot"}, "params.slot", "a reference is $world.<field>"),
    ({"slot": "$world.markers.dx_m"}, "params.slot", "a reference is $world.<field>"),  # per marker: no one value
])
def test_a_bad_param_names_the_file_the_field_and_the_rule(tmp_path: Path, params: dict, where: str,
                                                          words: str) -> None:
    with pytest.raises(ScenarioError) as info:
        _load(tmp_path, params=params)
    assert info.value.source.endswith("task.yaml") and info.value.where == where, str(info.value)
    assert words in info.value.problem, str(info.value)


def test_a_world_value_that_does_not_fit_the_param_is_refused_before_any_trial(tmp_path: Path) -> None:
    s = _load(tmp_path, params={"slot": "$world.bag.size"})
    with pytest.raises(ScenarioError, match=r"task.yaml: params.slot: must be one of lower-left.*got 'single' "
                                            r"\(the world's bag.size, drawn for seed 5\)"):
        plan_trials(s, plan_conditions(s, tmp_path / "out"), tmp_path / "out", tmp_path / "op.yaml", s.seeds)
    with pytest.raises(ScenarioError, match="params: must be a mapping"):
        _load(tmp_path, params=["slot"])
    with pytest.raises(ScenarioError, match="params.slot: ping has no mission Block: it takes no params"):
        _load(tmp_path, mission="ping", params={"slot": "lower-left"})
    with pytest.raises(ScenarioError, match=r"params.search_budget_s: teleop steps take only slot"):
        _load(tmp_path, mode=["supervisory", "teleop"], params={"search_budget_s": 100})


def test_each_trial_gets_its_params_as_param_flags_teleop_only_the_slot(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    import scenarios.mission_params as mp

    task = {"slot": mp.WorldRef("bag.slot"), "search_budget_s": 150.0}  # a task file naming more than teleop takes
    monkeypatch.setattr(mp, "_task_section", lambda mission: task)
    s = parse_scenario({**BASE, "mode": ["supervisory", "teleop"], "params": {"slot": "$world.bag.slot"},
                        "world": LOWER}, source="vs.yaml")
    trials = plan_trials(s, plan_conditions(s, tmp_path / "o"), tmp_path / "o", tmp_path / "op.yaml", s.seeds)
    for trial in trials:
        slot = trial_world(s, trial.seed)["bag"]["slot"]
        i = trial.argv.index("--param")
        expected = {"slot": slot} if trial.condition.mode == "teleop" else {"slot": slot, "search_budget_s": 150.0}
        assert trial.argv[i + 1] == f"slot={slot}" and trial.params == expected
    monkeypatch.undo()
    budget = _load(tmp_path, params={"search_budget_s": {"uniform": [20, 40]}})
    trial = plan_trials(budget, plan_conditions(budget, tmp_path / "p"), tmp_path / "p", tmp_path / "op.yaml", [7])[0]
    flags = [trial.argv[i + 1] for i, a in enumerate(trial.argv) if a == "--param"]
    assert flags == [format_param_arg(k, v) for k, v in trial.params.items()]
    assert dict(parse_param_arg(f, "remove-ctb") for f in flags) == trial.params  # what the run reads back
    assert set(trial.params) == {"slot", "search_budget_s"}  # the slot from the task's own file


def test_the_run_checks_its_param_flags_before_anything_starts() -> None:
    assert trial_setup("transfer-ctb", None, 3, {"to": "upper-right"})[1] == {"from": "lower-middle", "to": "upper-right"}
    assert parse_param_arg("search_budget_s=75", "remove-ctb") == ("search_budget_s", 75)
    with pytest.raises(FieldError, match=r"--param search_budget_s: must be a finite number in \[10, 600\], got 'x'"):
        parse_param_arg("search_budget_s=x", "remove-ctb")
    with pytest.raises(FieldError, match=r"--param: expected NAME=VALUE"):
        parse_param_arg("slot", "remove-ctb")
    with pytest.raises(ScenarioError, match=r"transfer-ctb.yaml: params.to: names lower-middle, as params.from does"):
        trial_setup("transfer-ctb", None, 3, {"to": "lower-middle"})
    with pytest.raises(FieldError, match=r"--param search_budget_s: teleop steps take only slot"):
        trial_setup("remove-ctb", None, 3, {"search_budget_s": 100}, "teleop")


def test_scenarios_run_refuses_a_bad_param_with_exit_2_before_anything_starts(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from scenarios.__main__ import app

    runner = CliRunner()
    for argv, words in ((["remove-ctb", "--param", "search_budget_s=5"], "--param search_budget_s: must be in [10, 600]"),
                        (["stow-ctb", "--param", "slot=lower-middle"], "world.bag.slot: is lower-middle"),
                        (["remove-ctb", "--param", "budget=5"], "--param budget: the remove_ctb Block declares no such"),
                        (["ping", "--param", "slot=lower-left"], "takes no --fault, --world or --param")):
        result = runner.invoke(app, ["run", *argv, "--out", str(tmp_path / "run")])
        assert result.exit_code == 2 and words in result.output, result.output
    assert not (tmp_path / "run").exists()
