"""`scenarios replay`: a finished trial's folder rebuilt into the same world and run in-process;
a folder it cannot replay is refused naming the file and why, before anything runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from flight.robot.sim.world_spec import WorldSpec
from scenarios.__main__ import app
from scenarios.replay import ReplayError, replay_trial, trial_inputs


def _trial(folder: Path, *, mission: str = "remove-ctb", faults: list | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps({"mission": mission, "seed": 3, "params": {"slot": "lower-middle"}}))
    (folder / "world.json").write_text(json.dumps(WorldSpec().to_dict()))
    (folder / "faults.json").write_text(json.dumps(faults or []))
    return folder


def test_a_trial_is_rebuilt_from_its_folder_and_the_link_and_runner_faults_are_left_out(tmp_path: Path) -> None:
    low = {"name": "marker_displaced", "params": {"object": "restraint", "offset_m": [0.0, 0.0, -0.02]}}
    outage = {"name": "link_outage", "params": {"start_s": 10.0, "duration_s": 30.0}}
    trial = _trial(tmp_path / "trial", faults=[low, outage])
    mission, params, seed, kept, world, left_out = trial_inputs(trial)
    assert (mission, params, seed, kept, left_out) == ("remove-ctb", {"slot": "lower-middle"}, 3, [low], ["link_outage"])
    said: list[str] = []
    end = replay_trial(trial, tmp_path / "out", max_s=4.0, say=said.append)
    assert said[0] == "left out (no link or runner here): link_outage"
    assert end.outcome is None and end.stopped == "the replay's limit of 4 mission s" and end.mission_s >= 4.0
    assert not end.truth["estop"] and end.truth["objects"]["ctb"]["position"]  # the oracle's truth of that world
    with pytest.raises(ReplayError, match="not empty"):
        replay_trial(trial, tmp_path / "out", max_s=4.0, say=said.append)


def test_a_stow_runs_its_setup_first_with_the_slot_the_world_drew(tmp_path: Path) -> None:
    trial = _trial(tmp_path / "trial", mission="stow-ctb")
    summary = {"mission": "stow-ctb", "seed": 3, "params": {"slot": "lower-right"}}
    (trial / "summary.json").write_text(json.dumps(summary))
    said: list[str] = []
    end = replay_trial(trial, tmp_path / "out", max_s=4.0, depth=2, say=said.append)
    # the nominal world's bag slot, the bag taken in one hand (the stow holds it so)
    assert said[0].split() == ["0.0", "s", "remove-ctb", "{'slot':", "'lower-middle',", "'two_hands':", "'failed'}"]
    assert end.outcome is None and end.stopped == "the replay's limit of 4 mission s"
    assert not any("stow-ctb" in line for line in said)  # the stow waits for its setup to succeed


@pytest.mark.parametrize("spoil, words", [
    (lambda t: (t / "summary.json").unlink(), r"summary\.json: cannot read"),
    (lambda t: (t / "world.json").write_text("{"), r"world\.json: not valid JSON"),
    (lambda t: (t / "summary.json").write_text(json.dumps({"mission": "ping"})), "mission: must be one of"),
    (lambda t: (t / "faults.json").write_text(json.dumps([{"name": "gremlins"}])), "unknown fault 'gremlins'"),
    (lambda t: (t / "world.json").write_text(json.dumps({"bag": {"mass_kg": -1}})), r"world\.json: .*mass_kg"),
])
def test_a_folder_that_cannot_be_replayed_is_refused_naming_the_file(tmp_path: Path, spoil, words: str) -> None:
    trial = _trial(tmp_path / "trial")
    spoil(trial)
    with pytest.raises(ReplayError, match=words):
        replay_trial(trial, tmp_path / "out", max_s=1.0, say=lambda _t: None)
    assert not (tmp_path / "out").exists()  # refused before anything was written
    result = CliRunner().invoke(app, ["replay", str(trial), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "scenarios replay:" in result.output and "Traceback" not in result.output
