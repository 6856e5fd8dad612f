"""Procedures checked against the library manifest (shared/procedure.py): the built-in mission
passes; every error of a broken one is named with its line and field; the manifest crosses
as compact bytes, and bytes that are not a manifest are refused."""

from __future__ import annotations

import zlib
from pathlib import Path

import msgpack
import pytest
import yaml

import flight.task_library  # noqa: F401  (registers the robot's library)
from flight.task_library import MISSION_FILE
from flight.taskforce import REGISTRY
from flight.taskforce.manifest import library_manifest
from shared.procedure import Manifest, ManifestError, ProcedureError, check_procedure, parse_procedure

TEXT = Path(MISSION_FILE).read_text()


@pytest.fixture(scope="module")
def manifest() -> Manifest:
    return Manifest.decode(library_manifest(REGISTRY).encode())


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


def test_the_manifest_is_compact_and_round_trips(manifest: Manifest) -> None:
    packed = library_manifest(REGISTRY).encode()
    # one small bulk message: 10.1 KB for 5 missions and the Tasks they are made of (each
    # param's type, default and range ride along), well under the link's 64 KB a task may use down
    assert len(packed) < 12 * 1024, len(packed)
    assert set(manifest.elements) >= {"remove_ctb", "plan_step", "recovering_step", "tactile_search"}
    plan = manifest.elements["plan_step"]
    assert plan.kind == "task" and "done" in plan.emits and plan.params["fresh_s"].range == (0.0, 30.0)


def test_the_built_in_mission_has_no_problems(manifest: Manifest) -> None:
    assert check_procedure(parse_procedure(TEXT, "remove_ctb.yaml", "remove_ctb"), manifest) == []


def test_every_problem_is_named_with_its_line_and_field(manifest: Manifest) -> None:
    broken = (TEXT.replace("timeout_s: 20.0", "timeout_s: -3")
              .replace("approach.succeeded -> press_buckle.start", "approach.finished -> press_buckle.start")
              .replace("type: tare_wrist, params: {side: right}", "type: tare_wrist, params: {side: right, grip: 2}")
              .replace("  - carry_clear.succeeded -> self.succeeded", "  - carry_clear.succeeded -> nowhere.start")
              .replace("slot: $slot,", "slot: $bay,")
              .replace("look: {type: wait_for_templates", "look: {type: wait_for_template"))
    issues = check_procedure(parse_procedure(broken, "broken.yaml", "remove_ctb"), manifest)
    found = {(i.line, i.field) for i in issues}
    assert (_line_of(broken, "wait_for_template"), "children.look.type") in found, issues
    assert (_line_of(broken, "grip: 2"), "children.tare_wrist.params.grip") in found, issues
    assert (_line_of(broken, "approach.finished"), "subscriptions[3]") in found, issues
    at = yaml.safe_load(TEXT)["subscriptions"].index("carry_clear.succeeded -> self.succeeded")
    assert (_line_of(broken, "nowhere.start"), f"subscriptions[{at}]") in found, issues
    assert (_line_of(broken, "slot: $bay,"), "children.move_to_rack.params.execute_params") in found, issues
    assert len(issues) == 5, [i.render("broken.yaml") for i in issues]
    text = "\n".join(i.render("broken.yaml") for i in issues)
    assert "unknown task type 'wait_for_template'" in text and "has no parameter 'grip'" in text
    assert "'$bay' names no parameter" in text and "emits" in text


def test_a_value_out_of_its_range_is_named(manifest: Manifest) -> None:
    broken = TEXT.replace("move_to_rack:\n    type: supervised_step\n    params:\n",
                          "move_to_rack:\n    type: supervised_step\n    params:\n      max_plan_failures: 500\n")
    issues = check_procedure(parse_procedure(broken, "b.yaml", "remove_ctb"), manifest)
    assert [(i.field, "must be in [1, 100], got 500" in i.message) for i in issues] == [
        ("children.move_to_rack.params.max_plan_failures", True)], issues


@pytest.mark.parametrize("text,words", [
    ("children: [a, b]", "expected a children"),
    ("outcomes: []\n", "at least one outcome"),
    ("children:\n  a: relay\n  a: relay\n", "duplicate name 'a'"),
    ("subscriptions:\n  - self.start to a.start\n", "source.event -> target.handler"),
    ("steps: 3\n", "unknown key 'steps'"),
    ("children: {a: [1, 2\n", "not valid YAML"),
])
def test_a_malformed_procedure_is_refused_at_its_line(text: str, words: str) -> None:
    with pytest.raises(ProcedureError, match=words) as info:
        parse_procedure(text, "p.yaml", "p")
    assert info.value.where.startswith("p.yaml:")


@pytest.mark.parametrize("data,words", [
    (b"not a manifest", "not a manifest"),
    (zlib.compress(msgpack.packb({"version": 99, "elements": {}})), "version"),
    (zlib.compress(msgpack.packb({"version": 1, "elements": {"x": {"kind": "robot"}}})), "manifest.elements.x"),
    (zlib.compress(msgpack.packb({"version": 1, "elements": {"x": {"kind": "task", "emits": [], "accepts": [],
                                                                    "params": {"p": {"type": "complex"}}}}})), "complex"),
    (zlib.compress(b"\x00" * (8 * 1024 * 1024)), "inflates beyond"),
    (b"\x00" * (300 * 1024), "at most"),
])
def test_bytes_that_are_not_a_manifest_are_refused(data: bytes, words: str) -> None:
    with pytest.raises(ManifestError, match=words):
        Manifest.decode(data)
