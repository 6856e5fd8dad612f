"""`ground procedure check / import` against a library manifest saved from the flight's: every
error named with file, line and field, the exit code saying so; a crew procedure becomes a
Block that passes the same check, and the step the library cannot do is named."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

import flight.task_library  # noqa: F401  (the flight's library, for its manifest)
from flight.task_library import MISSION_FILE
from flight.taskforce import REGISTRY
from flight.taskforce.manifest import library_manifest
from ground.cli import app
from ground.procedures import pack
from shared.procedure import Manifest, check_procedure, parse_procedure

ROOT = Path(__file__).resolve().parents[2]
CREW = ROOT / "scenarios" / "procedures" / "crew-remove-ctb.yaml"


@pytest.fixture(scope="module")
def manifest_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("m") / "library.manifest"
    path.write_bytes(library_manifest(REGISTRY).encode())
    return path


def test_check_passes_the_built_in_mission_and_names_each_error(tmp_path: Path, manifest_file: Path) -> None:
    runner = CliRunner()
    ok = runner.invoke(app, ["procedure", "check", str(MISSION_FILE), "--manifest", str(manifest_file)])
    assert ok.exit_code == 0 and "no problems" in ok.output, ok.output
    broken = tmp_path / "remove_ctb.yaml"
    broken.write_text(MISSION_FILE.read_text().replace("timeout_s: 20.0", "timeout_s: -3")
                      .replace("type: tare_wrist, params: {side: right}", "type: tare_wrists, params: {side: right}"))
    bad = runner.invoke(app, ["procedure", "check", str(broken), "--manifest", str(manifest_file)])
    assert bad.exit_code == 1, bad.output
    lines = [line for line in bad.output.splitlines() if line.startswith(str(broken))]
    assert len(lines) == 2, bad.output
    text = broken.read_text().splitlines()
    look = next(i for i, line in enumerate(text, 1) if "timeout_s: -3" in line)
    tare = next(i for i, line in enumerate(text, 1) if "type: tare_wrists" in line)
    assert f":{look}: children.look.params.timeout_s:" in lines[0] and "must be in [0.1, 3600], got -3" in lines[0], bad.output
    assert f":{tare}: children.tare_wrist.type: unknown task type 'tare_wrists'" in lines[1], bad.output


def test_check_without_a_manifest_says_how_to_get_one(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["procedure", "check", str(MISSION_FILE), "--manifest", str(tmp_path / "none")])
    assert res.exit_code == 2 and "no usable manifest" in res.output, res.output


def test_a_crew_procedure_becomes_a_block_and_the_unknown_step_is_named(tmp_path: Path, manifest_file: Path) -> None:
    out = tmp_path / "crew_remove_ctb.yaml"
    res = CliRunner().invoke(app, ["procedure", "import", str(CREW), "--out", str(out), "--manifest", str(manifest_file)])
    assert res.exit_code == 0, res.output
    assert "step 9" in res.output and "log stowage change" in res.output, res.output
    text = out.read_text()
    doc = parse_procedure(text, str(out), "crew_remove_ctb")
    assert check_procedure(doc, Manifest.decode(manifest_file.read_bytes())) == []
    assert list(doc.children) == ["s1_go_to", "s2_locate", "s3_position_at", "s4_release", "s5_tare_wrist", "s6_grasp",
                                  "s7_pull_out", "s8_verify_held", "s10_lift", "s11_carry_clear"]
    assert doc.children["s1_go_to"].params["execute_params"]["slot"] == "lower-left"
    # one step after the other; any failure fails the whole
    subs = {(s.source, s.event, s.target) for s in doc.subscriptions}
    assert ("s8_verify_held", "succeeded", "s10_lift") in subs and ("s5_tare_wrist", "done", "s6_grasp") in subs
    assert ("s11_carry_clear", "succeeded", "self") in subs and ("s4_release", "failed", "self") in subs
    assert len(pack(text)) < 3584  # it fits one command


def test_a_crew_procedure_without_steps_is_refused(tmp_path: Path, manifest_file: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("title: nothing to do\n")
    res = CliRunner().invoke(app, ["procedure", "import", str(bad), "--manifest", str(manifest_file)])
    assert res.exit_code == 2 and "steps" in res.output, res.output


def test_send_signs_the_checked_procedure_and_refuses_a_wrong_one(tmp_path: Path, manifest_file: Path) -> None:
    # a procedure with a problem sends nothing; a right one goes as ONE signed `procedure`
    # command whose data inflates to the file
    import zlib

    from shared.auth import Verifier, load_keys
    from shared.protocol import decode
    from tests.ground.helpers import GroundDB

    db = GroundDB(tmp_path)
    good = tmp_path / "wait_a_bit.yaml"
    good.write_text("children:\n  hold: {type: wait, params: {duration: 0.5}}\n"
                    "subscriptions:\n  - self.start -> hold.start\n  - hold.done -> self.succeeded\n")
    bad = tmp_path / "wait_wrong.yaml"
    bad.write_text(good.read_text().replace("duration: 0.5", "duration: -1"))
    runner = CliRunner()
    args = ["--run-dir", str(tmp_path), "--keys", str(db.keys), "--manifest", str(manifest_file), "--no-wait"]
    refused = runner.invoke(app, ["procedure", "send", str(bad), *args])
    assert refused.exit_code == 1 and "children.hold.params.duration" in refused.output, refused.output
    assert db.store.conn.execute("SELECT COUNT(*) FROM commands").fetchone()[0] == 0
    sent = runner.invoke(app, ["procedure", "send", str(good), *args])
    assert sent.exit_code == 0, sent.output
    [(name, payload)] = db.store.conn.execute("SELECT name, payload FROM commands").fetchall()
    command = decode(payload)
    assert name == "procedure" and command.args["name"] == "wait_a_bit"
    assert zlib.decompress(command.args["data"]).decode() == good.read_text()
    Verifier(load_keys(db.keys)).verify(command, now=command.issued_at + 1)  # signed with the operator's key
