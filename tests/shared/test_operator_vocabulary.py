"""The operator's vocabulary has one home (shared/operator_vocabulary.py): no other module lists
action, response or autonomy level names of its own, and the ground's check of a correction and
the flight's refuse at the same limits."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from flight.affordance.scene import OffsetRejected, PlacementRejected, PlanningScene
from flight.affordance.template import TemplateLibrary
from ground.actions import ActionError, adjust_params, autonomy_params, place_params
from shared.operator_vocabulary import (
    AUTONOMY_LEVELS, MAX_OFFSET_M, MAX_PLACE_M, MAX_ROTATION_DEG, OPERATOR_ACTIONS, Action, AutonomyLevel,
)

ROOT = Path(__file__).resolve().parents[2]
HOME = ROOT / "shared" / "operator_vocabulary.py"
_NAMES = {"actions": set(OPERATOR_ACTIONS), "autonomy levels": set(AUTONOMY_LEVELS)}
# Lists that only look like the vocabulary: (file, words) -> why they are something else.
_NOT_THE_VOCABULARY = {
    ("scenarios/scenario_file.py", frozenset({"low", "high"})): "the bounds of a uniform distribution",
}


def _event_lists(tree: ast.AST) -> set[int]:
    """ids of the literals a Task declares as its ``events`` (TaskForce event names, another vocabulary)."""
    return {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Assign)
            and any(isinstance(t, ast.Name) and t.id == "events" for t in node.targets)}


def second_homes(paths: list[Path], root: Path = ROOT) -> list[str]:
    """Tuple, list or set literals of two or more strings that are all action names, or all
    autonomy level names: a list of the vocabulary written out again."""
    found = []
    quoted = [f"{q}{n}{q}" for names in _NAMES.values() for n in names for q in "'\""]
    for path in paths:
        text = path.read_text()
        if sum(q in text for q in quoted) < 2:  # no literal of two names: nothing to parse
            continue
        tree = ast.parse(text, filename=str(path))
        events = _event_lists(tree)
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Tuple, ast.List, ast.Set)) or id(node) in events or len(node.elts) < 2:
                continue
            if not all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
                continue
            words = {e.value for e in node.elts}
            if (path.relative_to(root).as_posix(), frozenset(words)) in _NOT_THE_VOCABULARY:
                continue
            for what, names in _NAMES.items():
                if words <= names:
                    found.append(f"{path.relative_to(root)}:{node.lineno}: {sorted(words)} ({what})")
    return found


def _sources() -> list[Path]:
    return [p for part in ("flight", "ground", "scenarios", "shared") for p in (ROOT / part).rglob("*.py") if p != HOME]


def test_no_module_lists_the_vocabulary_again() -> None:
    assert second_homes(_sources()) == []


def test_the_check_sees_a_list_written_out_again(tmp_path: Path) -> None:
    probe = tmp_path / "ground" / "probe.py"
    probe.parent.mkdir()
    probe.write_text('LEVELS = ("full", "high", "low", "off")\n'
                     'def f(r):\n    return r in ["retry", "abort"]\n'
                     'class T:\n    events = ("retry", "adjust")\n'
                     'OPS = ("start", "pause")\n')
    found = second_homes([probe], root=tmp_path)
    assert [f.split(": ", 1)[0] for f in found] == ["ground/probe.py:1", "ground/probe.py:3"]


def test_levels_and_actions_read_as_the_wire_writes_them() -> None:
    assert AUTONOMY_LEVELS == ("full", "high", "low", "off")
    assert [AutonomyLevel.parse(n).label for n in AUTONOMY_LEVELS] == list(AUTONOMY_LEVELS)
    assert AutonomyLevel.parse("LOW") is AutonomyLevel.LOW and AutonomyLevel.parse(2) is AutonomyLevel.HIGH
    with pytest.raises(ValueError, match="unknown autonomy level 'max' \\(known: full, high, low, off\\)"):
        AutonomyLevel.parse("max")
    with pytest.raises(ValueError, match="unknown autonomy level 7"):
        AutonomyLevel.parse(7)
    assert Action.RETRY == "retry" and f"{Action.RESET}" == "reset"
    with pytest.raises(ActionError, match="autonomy level: must be one of full, high, low, off"):
        autonomy_params("sometimes")


def _scene() -> PlanningScene:
    scene = PlanningScene(TemplateLibrary())
    scene.place("restraint", "restraint_buckle", [2.0, 0.0, 1.1], [0, 0, 0], 0.0)
    return scene


def test_ground_and_flight_refuse_a_correction_at_the_same_limits() -> None:
    """An offset at the limit on one axis passes both checks; a little more fails both."""
    scene = _scene()
    for key, limit, axis in (("dz", MAX_OFFSET_M, 2), ("dyaw", MAX_ROTATION_DEG, 5)):
        offset = np.zeros(6)
        offset[axis] = limit
        adjust_params("restraint", **{key: limit})
        scene.set_offset("restraint", offset[:3], offset[3:])
        offset[axis] = 1.01 * limit
        with pytest.raises(ActionError, match=rf"{key}: must be in \[-{limit:g}, {limit:g}\]"):
            adjust_params("restraint", **{key: 1.01 * limit})
        with pytest.raises(OffsetRejected, match="exceeds"):
            scene.set_offset("restraint", offset[:3], offset[3:])
    far = [MAX_PLACE_M * 1.01, 0.0, 0.0]
    place_params("ctb", [MAX_PLACE_M * 0.99, 0.0, 0.0])
    with pytest.raises(ActionError, match=f"beyond the {MAX_PLACE_M:g} m of the work site"):
        place_params("ctb", far)
    with pytest.raises(PlacementRejected, match=f"beyond the {MAX_PLACE_M:g} m of the work site"):
        PlanningScene(TemplateLibrary()).place("ctb", "ctb", far, [0, 0, 0], 0.0)
