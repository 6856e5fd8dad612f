"""Scenario files: the shipped ones load, bad ones are refused naming the file and the field,
and the per-trial fault draw is deterministic and has the file's shares."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from scenarios.scenario_file import (
    ScenarioError, format_fault_arg, load_operator, load_scenario, operator_to_dict, parse_fault_arg,
    parse_scenario, trial_faults,
)

ROOT = Path(__file__).resolve().parents[2]
GOOD = {
    "mission": "ping",
    "link": "lunar",
    "trials": 3,
    "faults": [{"name": "marker_displaced", "probability": 0.5,
                "params": {"object": "restraint", "offset_m": [0, 0, {"uniform": [-0.03, -0.01]}]}}],
}


def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_paper_file_reproduces_the_papers_conditions() -> None:
    s = load_scenario(ROOT / "scenarios" / "remove-ctb-paper.yaml")
    assert (s.mission, s.modes, s.trials, s.time_limit_s) == ("remove-ctb", ("supervisory",), 20, 300.0)
    assert s.link_paths[0].name == "lunar.yaml"
    drawn = [trial_faults(s, seed) for seed in s.seeds]
    marker = [p for faults in drawn for n, p in faults if n == "marker_displaced"]
    estop = [p for faults in drawn for n, p in faults if n == "estop_fault"]
    assert len(marker) == 2 and len(estop) == 1  # the paper's 10 % and 5 % of 20
    for params in marker:
        assert params["object"] == "restraint"
        assert params["offset_m"][:2] == [0.0, 0.0] and -0.03 <= params["offset_m"][2] <= -0.01
    assert s.reference["success"] == pytest.approx(0.85)


def test_nominal_file_loads() -> None:
    s = load_scenario(ROOT / "scenarios" / "remove-ctb-nominal.yaml")
    assert s.faults == () and s.trials == 5 and all(trial_faults(s, seed) == [] for seed in s.seeds)


@pytest.mark.parametrize(
    "change, where, words",
    [
        ({"faults": [{"name": "marker_moved", "params": {}}]}, "faults[0].name", "must be one of marker_displaced, marker_noise"),
        ({"faults": [{"name": "marker_displaced", "params": {"object": "ctb", "offset_m": [0, 0, -3]}}]},
         "faults[0].params.offset_m[2]", "must be in [-0.5, 0.5], got -3"),
        ({"faults": [{"name": "plan_failures", "params": {"count": 2.5}}]},
         "faults[0].params.count", "integer"),
        ({"faults": [{"name": "camera_dropout", "params": {"start_s": 3}}]},
         "faults[0].params.duration_s", "required"),
        ({"faults": [{"name": "bag_friction", "probability": 1.5, "params": {"mu": 0.3}}]},
         "faults[0].probability", "must be in [0, 1], got 1.5"),
        ({"faults": [{"name": "stiff_buckle", "params": {"force_n": {"uniform": [30, 10]}}}]},
         "faults[0].params.force_n.uniform", "low must be <= high"),
        ({"faults": [{"name": "estop_fault", "params": {"at_s": 5, "when": 3}}]},
         "faults[0].params.when", "unknown field"),
        ({"trails": 20}, "trails", "unknown field"),
        ({"mode": "autonomous"}, "mode", "supervisory, teleop"),
        ({"mission": "fetch"}, "mission", "ping, remove-ctb"),
        ({"link": "venus"}, "link", "known profiles"),
        ({"trials": 0}, "trials", "[1,"),
        ({"operator": {"response_time_s": {"distribution": "gamma"}}},
         "operator.response_time_s.distribution", "lognormal"),
        ({"reference": {"success": 0.8, "success_with_help": 0.1, "failed": 0.2}}, "reference", "add up"),
        ({"operator": {"estop_response": "ignore"}}, "operator.estop_response", "reset, abort"),
        ({"faults": [{"name": "marker_displaced",
                      "params": {"object": "ctb", "offset_m": [0, 0, 0], "rot_deg": [0, 90, 0]}}]},
         "faults[0].params.rot_deg[1]", "must be in [-45, 45], got 90"),
        ({"faults": [{"name": "flight_crash", "params": {"step": "pull", "restart_after_s": 10}}]},
         "faults[0].params.step", "must be one of move_to_rack, look, approach, press_buckle"),
        ({"faults": [{"name": "flight_crash", "params": {"step": "pull_bag", "restart_after_s": -1}}]},
         "faults[0].params.restart_after_s", "must be in [0, 3600], got -1"),
        ({"mode": ["supervisory", "teleop"],
          "faults": [{"name": "flight_crash", "params": {"step": "pull_bag", "restart_after_s": 10}}]},
         "faults[0]", "supervisory mode only"),
    ],
)
def test_bad_files_name_file_and_field(tmp_path: Path, change: dict, where: str, words: str) -> None:
    path = _write(tmp_path, {**GOOD, **change})
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.where == where
    assert words in info.value.problem
    assert str(path) in str(info.value)


def test_link_by_path_relative_to_the_file(tmp_path: Path) -> None:
    (tmp_path / "mine.yaml").write_text((ROOT / "ops/links/iss.yaml").read_text())
    data = {k: v for k, v in GOOD.items() if k != "link"}
    s = load_scenario(_write(tmp_path, {**data, "links": ["mine.yaml", "lunar"]}))
    assert s.link_paths == ((tmp_path / "mine.yaml").resolve(), (ROOT / "ops/links/lunar.yaml").resolve())


def test_fault_draw_is_deterministic_with_the_files_share() -> None:
    s = parse_scenario(GOOD)
    assert [trial_faults(s, seed) for seed in range(50)] == [trial_faults(s, seed) for seed in range(50)]
    hits = sum(bool(trial_faults(s, seed)) for seed in range(2000))
    assert 900 < hits < 1100  # probability 0.5
    offsets = {trial_faults(s, seed)[0][1]["offset_m"][2] for seed in range(200) if trial_faults(s, seed)}
    assert len(offsets) > 50 and all(-0.03 <= z <= -0.01 for z in offsets)


def test_adding_a_fault_leaves_the_others_draw_alone() -> None:
    s1 = parse_scenario(GOOD)
    extra = {"name": "estop_fault", "probability": 0.3, "params": {"at_s": 60}}
    s2 = parse_scenario({**GOOD, "faults": [extra, *GOOD["faults"]]})
    for seed in range(100):
        marker = [f for f in trial_faults(s2, seed) if f[0] == "marker_displaced"]
        assert marker == trial_faults(s1, seed)


def test_fault_argument_round_trip_and_errors() -> None:
    params = {"object": "restraint", "offset_m": [0.0, 0.0, -0.02]}
    text = format_fault_arg("marker_displaced", params)
    assert text == "marker_displaced:object=restraint,offset_m=[0,0,-0.02]"
    assert parse_fault_arg(text) == ("marker_displaced", params)
    assert parse_fault_arg("plan_failures:count=5") == ("plan_failures", {"count": 5})
    tilted = "marker_displaced:object=ctb,offset_m=[0,0,0],rot_deg=[0,0,2]"  # rot_deg may be left out, or given
    assert parse_fault_arg(tilted)[1]["rot_deg"] == [0.0, 0.0, 2.0]
    with pytest.raises(ScenarioError, match="fault.name: must be one of marker_displaced"):
        parse_fault_arg("gremlins:count=5")
    with pytest.raises(ScenarioError, match="params.count"):
        parse_fault_arg("plan_failures:count=lots")


def test_flight_crash_argument_and_its_bad_input() -> None:
    crash = "flight_crash:step=pull_bag,restart_after_s=10"
    assert parse_fault_arg(crash) == ("flight_crash", {"step": "pull_bag", "restart_after_s": 10.0})
    assert parse_fault_arg(crash + ",after_s=4.5")[1]["after_s"] == 4.5  # how far into the step's motion
    for bad, where, words in [
        ("flight_crash:step=pul_bag,restart_after_s=10", "params.step", "must be one of move_to_rack"),
        ("flight_crash:step=pull_bag,restart_after_s=-10", "params.restart_after_s", "must be in [0, 3600], got -10"),
        ("flight_crash:step=pull_bag,restart_after_s=inf", "params.restart_after_s", "finite"),
        ("flight_crash:step=pull_bag", "params.restart_after_s", "required"),
        ("flight_crash:step=pull_bag,restart_after_s=10,after_s=-1", "params.after_s", "must be in [0, 3600], got -1"),
        ("flight_crash:step=pull_bag,restart_s=10", "params.restart_s", "unknown field"),
    ]:
        with pytest.raises(ScenarioError) as info:
            parse_fault_arg(bad)
        assert info.value.where.endswith(where) and words in info.value.problem, (bad, str(info.value))


def test_operator_file_round_trip_and_errors(tmp_path: Path) -> None:
    s = load_scenario(ROOT / "scenarios" / "remove-ctb-paper.yaml")
    path = tmp_path / "operator.yaml"
    path.write_text(yaml.safe_dump(operator_to_dict(s.operator)))
    assert load_operator(path) == s.operator
    path.write_text("correction_error_mm: -1\n")
    with pytest.raises(ScenarioError) as info:
        load_operator(path)
    assert info.value.where == "correction_error_mm" and str(path) in str(info.value)


def test_every_scenario_file_of_the_project_loads() -> None:
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    assert len(files) >= 6
    for path in files:
        s = load_scenario(path)
        assert s.trials >= 1 and all(isinstance(trial_faults(s, seed), list) for seed in s.seeds), path
