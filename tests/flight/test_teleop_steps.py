"""The teleoperation steps come from their file: the shipped one loads and every step builds;
a wrong entry is refused naming the file, the field and why."""

from __future__ import annotations

from pathlib import Path

import pytest

from flight.teleop_steps import TeleopStepsError, load_teleop_steps


def test_the_shipped_steps_load_in_order() -> None:
    steps = load_teleop_steps()
    assert list(steps)[:3] == ["move_to_rack", "look", "approach"] and len(steps) == 12
    assert steps["press_buckle"].element == "supervised_step"
    assert steps["move_to_rack"].params["slot"] == "$slot"


@pytest.mark.parametrize(("entry", "field", "why"), [
    ("{type: move_near_objekt, params: {}}", "steps.go.type", "not an element of the flight's library"),
    ("{type: wait_for_templates, params: {objects: [ctb], time_out_s: 20.0}}", "steps.go.params", "time_out_s"),
    ("{type: wait_for_templates, params: {objects: [ctb], timeout_s: -1.0}}", "steps.go.params", "timeout_s"),
    ("{type: wait_for_templates, param: {}}", "steps.go", "type and params"),
    ("[wait_for_templates]", "steps.go", "type and params"),
])
def test_a_wrong_step_names_the_file_and_field(tmp_path: Path, entry: str, field: str, why: str) -> None:
    path = tmp_path / "steps.yaml"
    path.write_text(f"steps:\n  look: {{type: wait_for_templates, params: {{objects: [ctb]}}}}\n  go: {entry}\n")
    with pytest.raises(TeleopStepsError) as refused:
        load_teleop_steps(path)
    assert refused.value.source == str(path) and refused.value.where == field and why in refused.value.problem


def test_a_file_without_steps_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "steps.yaml"
    path.write_text("step: {}\n")
    with pytest.raises(TeleopStepsError, match="steps: must be a mapping"):
        load_teleop_steps(path)
