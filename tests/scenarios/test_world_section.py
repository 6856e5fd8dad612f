"""The scenario file's world section: parsed, drawn per seed (one seed, one world), refused
out of range naming the file, the field and the range; no section is the nominal world; the
sweep passes each seed's world to its trials and takes its base seed from --seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

import scenarios.sweep as sweep
from flight.robot.sim.world_spec import WorldSpec, world_from_dict
from scenarios.__main__ import app
from scenarios.scenario_file import ScenarioError, load_scenario, parse_scenario, trial_world
from scenarios.world_draw import draw_world, load_world_file, parse_world

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "remove-ctb-paper.yaml"
BASE = {"mission": "remove-ctb", "link": "lunar", "trials": 2, "seed": 5}


def test_the_paper_world_draws_the_same_world_from_the_same_seed() -> None:
    s = load_scenario(PAPER)
    assert s.world is not None
    first = [trial_world(s, seed) for seed in s.seeds[:6]]
    assert first == [trial_world(load_scenario(PAPER), seed) for seed in s.seeds[:6]]
    assert len({json.dumps(w, sort_keys=True) for w in first}) == 6  # each seed its own world
    assert len({w["bag"]["slot"] for w in first}) >= 2  # the bag is not always in one slot
    for w in first:
        spec = world_from_dict(w)  # concrete and valid
        assert spec.bag.slot.startswith("lower-") and abs(spec.bag.sideways_m) <= 0.05 and abs(spec.bag.yaw_deg) <= 8
        assert 1.8 <= spec.bag.mass_kg <= 15 and 10 <= spec.restraint.buckle_force_n <= 25
        # every marker's print error: the target's (bag 7, 8; buckle 3), the other bags' (10-33) and
        # rack two's labels (40, 41)
        assert {3, 7, 8} <= set(spec.markers) <= {3, 7, 8, *range(10, 34), 40, 41} and spec.sensing.seed in s.seeds
        assert spec.bag.slot not in spec.others
    # a concrete world is a valid section and draws to itself
    assert draw_world(parse_world(first[0], "w"), 999, "w") == first[0]


def test_adding_a_world_field_leaves_the_other_draws_alone() -> None:
    one = parse_scenario({**BASE, "world": {"bag": {"sideways_m": {"uniform": [-0.05, 0.05]}}}})
    two = parse_scenario({**BASE, "world": {"bag": {"sideways_m": {"uniform": [-0.05, 0.05]},
                                                    "mass_kg": {"normal": [5, 1]}}}})
    assert trial_world(one, 7)["bag"]["sideways_m"] == trial_world(two, 7)["bag"]["sideways_m"]


def test_no_world_section_is_the_nominal_world() -> None:
    s = parse_scenario(BASE)
    assert s.world is None and trial_world(s, 5) is None
    assert world_from_dict({}) == WorldSpec() == world_from_dict(WorldSpec().to_dict())


@pytest.mark.parametrize("world, where, words", [
    ({"bag": {"mass_kg": -2}}, "world.bag.mass_kg", "in [1.8, 15] kg, got -2"),
    ({"bag": {"mass_kg": {"uniform": [1, 5]}}}, "world.bag.mass_kg.uniform[0]", "in [1.8, 15] kg"),
    ({"bag": {"slot": "lower-centre"}}, "world.bag.slot", "one of lower-left, lower-middle"),
    ({"bag": {"slot": {"choice": ["upper-left", "attic"]}}}, "world.bag.slot.choice[1]", "got 'attic'"),
    ({"bag": {"sideways_m": 0.15, "yaw_deg": 8}}, "world.bag.sideways_m", "through its bay's wall"),
    ({"bag": {"depth_m": -0.15, "yaw_deg": 20}}, "world.bag.depth_m", "outside its bay"),
    ({"bag": {"size": "double"}}, "world.bag.size", "one of single, half"),
    ({"bag": {"mass": 5}}, "world.bag.mass", "unknown field"),
    ({"others": {"cellar": "box"}}, "world.others.cellar", "no such slot"),
    ({"markers": {"dx_m": {"uniform": [0, 0.02]}}}, "world.markers.dx_m.uniform[1]", "in [-0.01, 0.01] m"),
    ({"restraint": {"buckle_force_n": {"normal": [15, -1]}}}, "world.restraint.buckle_force_n.normal[1]", "must be >= 0, got -1"),
    ({"sensing": {"blur_px": {"gauss": [1, 2]}}}, "world.sensing.blur_px", "one key of uniform, normal"),
    ({"rack": {"yaw_deg": 10}}, "world.rack.yaw_deg", "in [-3, 3] deg"),
])
def test_bad_world_values_name_the_file_the_field_and_the_range(tmp_path: Path, world: dict, where: str,
                                                                words: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**BASE, "world": world}))
    with pytest.raises(ScenarioError) as info:
        s = load_scenario(path)
        trial_world(s, 5)  # fit in the bay is checked on the drawn world
    assert info.value.source == str(path) and info.value.where == where, str(info.value)
    assert words in info.value.problem, str(info.value)


def test_run_takes_a_world_file_and_refuses_a_bad_one_before_starting(tmp_path: Path) -> None:
    good = tmp_path / "w.yaml"
    good.write_text(yaml.safe_dump({"bag": {"sideways_m": {"uniform": [-0.05, 0.05]}}}))
    assert load_world_file(good, 3) == load_world_file(good, 3) != load_world_file(good, 4)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"bag": {"mass_kg": 40}}))
    result = CliRunner().invoke(app, ["run", "remove-ctb", "--world", str(bad), "--out", str(tmp_path / "r")])
    assert result.exit_code == 2 and f"{bad}: bag.mass_kg: must be in [1.8, 15] kg" in result.output, result.output
    assert not (tmp_path / "r").exists()


def test_sweep_draws_each_seeds_world_for_its_trials_and_takes_a_base_seed(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**BASE, "world": {"bag": {"sideways_m": {"uniform": [-0.05, 0.05]}}}}))
    seen = []

    def fake_run_sweep(scenario, out, **kw):
        seen.append(scenario.seed)
        conds = sweep.plan_conditions(scenario, out)
        plan = sweep.plan_trials(scenario, conds, out, out / "operator.yaml", scenario.seeds)
        for t in plan:
            world = json.loads(Path(t.argv[t.argv.index("--world") + 1]).read_text())
            assert world == trial_world(scenario, t.seed)
        return conds, []

    monkeypatch.setattr(sweep, "run_sweep", fake_run_sweep)
    monkeypatch.setattr(sweep, "write_report", lambda *a, **k: [])
    result = CliRunner().invoke(app, ["sweep", str(path), "--seed", "300", "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert seen == [300]
    assert sorted(p.name for p in (tmp_path / "o" / "worlds").iterdir()) == ["300.json", "301.json"]


def test_a_world_the_flight_cannot_build_fails_the_trial_with_that_reason(tmp_path: Path) -> None:
    from scenarios.run import Stack

    from shared.auth import generate_key

    generate_key(tmp_path / "keys", "k")
    with Stack(tmp_path / "run", "lunar", sim=True, world={"bag": {"mass_kg": -1}}, keys_dir=tmp_path / "keys") as stack:
        with pytest.raises(RuntimeError) as info:
            stack.start_all()
    assert "flight exited with code 2" in str(info.value) and "bag.mass_kg: must be in [1.8, 15] kg" in str(info.value)


def test_a_drawn_world_written_as_json_reads_back_with_its_tiny_values(tmp_path: Path) -> None:
    # a sweep writes each trial's world as JSON; a marker error of a few micrometres comes out
    # as -8e-06, which YAML 1.1 reads as text: the trial then could not start
    path = tmp_path / "7062.json"
    path.write_text(json.dumps({"markers": {"8": {"dx_m": -8e-06, "dy_m": 3e-06, "rot_deg": 0.1}}}))
    world = load_world_file(path, seed=7062)
    assert world["markers"]["8"]["dx_m"] == -8e-06 and world["markers"]["8"]["dy_m"] == 3e-06
