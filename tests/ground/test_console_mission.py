"""The mission's operator side of the Console and CLI, on a station database: local checks of
actions (nothing sent when refused), help requests with their snapshot file, answers that close
them, the mirrored tree, and what the CLI prints."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from ground import cli as ground_cli
from ground.cli import app
from ground.console import ConsoleError
from shared.auth import Verifier, load_keys
from shared.protocol import Ack, FinalReport, HelpRequest, OperatorAction, Rejection, decode
from shared.states import ElementState as S
from shared.states import element_id
from shared.tree_mirror import TreeMirror, encode_change, snapshot_message
from tests.ground.helpers import GroundDB

JPEG = b"\xff\xd8\xff\xe0" + bytes(range(256)) * 8 + b"\xff\xd9"
EST = {"restraint": {"position": [0.61, -0.12, 1.05], "quaternion": [1.0, 0.0, 0.0, 0.0]}}


def _help(hid: str = "h1", **kw) -> HelpRequest:
    ctx = {"tried": [{"event": "failed", "reason": "search_exhausted"}], "estimates": EST}
    return HelpRequest(hid, "remove_ctb.press_buckle.check", kw.get("reason", "the strap did not move"), ctx,
                       ["retry", "skip", "adjust", "abort"], JPEG, 90.0)


def _sent(db: GroundDB) -> list[tuple]:
    return db.store.conn.execute("SELECT id, kind, name, args, payload FROM commands ORDER BY rowid").fetchall()


@pytest.mark.parametrize("offsets, words", [
    ({"dz": 0.2}, r"dz: must be in \[-0.1, 0.1\] m, got 0.2 \(the most an adjust may move a template"),
    ({"dx": -0.11}, "metres"),
    ({"dyaw": 25.0}, "degrees, not radians"),
    ({"dx": float("nan")}, "finite"),
    ({"dq": 0.01}, r"dq: unknown field \(allowed: dpitch, droll, dx, dy, dyaw, dz\)"),
])
def test_out_of_range_adjust_is_refused_locally_and_nothing_is_sent(tmp_path, offsets, words):
    db = GroundDB(tmp_path)
    with pytest.raises(ConsoleError, match=words):
        db.console().adjust("restraint", **offsets)
    with pytest.raises(ConsoleError, match="not a name"):
        db.console().adjust("rest raint", dz=0.01)
    with pytest.raises(ConsoleError, match="full, high, low, off"):
        db.console().autonomy("max")
    assert _sent(db) == []


@pytest.mark.parametrize("name, args, lifetime, words", [
    ("ping", {}, float("nan"), "lifetime: must be a finite number > 0 s, got nan"),
    ("ping", {}, float("inf"), "lifetime: must be a finite number > 0 s, got inf"),
    ("ping", {}, -5.0, "lifetime: must be > 0 s, got -5.0"),
    ("pi ng", {}, None, "not a name"),
    ("ping", {"x": float("nan")}, None, "non-finite"),
    ("ping", {"p": [1.0, float("-inf")]}, None, "non-finite"),
])
def test_a_command_the_board_would_refuse_is_refused_before_signing(tmp_path, name, args, lifetime, words):
    db = GroundDB(tmp_path)
    with pytest.raises(ConsoleError, match=words):
        db.console().send(name, args, lifetime=lifetime)
    assert _sent(db) == []
    first = db.console().send("ping", {"x": 1.5})  # no sequence number was spent on the refusal
    assert first.endswith(".1")


@pytest.mark.parametrize("position, rpy, words", [
    ([2030.0, -200.0, 1160.0], [0, 0, 180], "metres, not millimetres"),
    ([2.0, 0.0], [0, 0, 0], r"position: must be a list of 3 numbers, got \[2.0, 0.0\]"),
    ([2.0, float("inf"), 1.1], [0, 0, 0], r"position\[1\]: must be a finite number, got inf"),
    ([2.0, 0.0, 1.1], [0, 0, 3.14e3], "degrees, not radians"),
])
def test_out_of_range_place_is_refused_locally_and_nothing_is_sent(tmp_path, position, rpy, words):
    db = GroundDB(tmp_path)
    with pytest.raises(ConsoleError, match=words):
        db.console().place("restraint", position, rpy)
    assert _sent(db) == []


def test_actions_are_signed_like_commands_with_their_params(tmp_path):
    db = GroundDB(tmp_path)
    db.down(_help())
    c = db.console()
    ids = [c.adjust("restraint", dz=0.021, dyaw=-3.0, request="h1"), c.pause("remove_ctb.pull_bag"),
           c.resume("remove_ctb.pull_bag"), c.autonomy("low"), c.abort(),
           c.place("restraint", [2.03, -0.2, 1.16], (0, 0, 180))]
    rows = _sent(db)
    assert [r[0] for r in rows] == ids and all(r[1] == "action" for r in rows)
    verifier = Verifier(load_keys(db.keys))
    msgs = [decode(r[4]) for r in rows]
    for m in msgs:
        assert isinstance(m, OperatorAction)
        verifier.verify(m, now=db.clock.now() + 5)  # authentic, fresh, in sequence
    adjust = msgs[0]
    assert (adjust.action, adjust.request) == ("adjust", "h1")
    assert adjust.params == {"object": "restraint", "dx": 0.0, "dy": 0.0, "dz": 0.021, "droll": 0.0, "dpitch": 0.0,
                             "dyaw": -3.0}
    assert (msgs[1].action, msgs[1].target) == ("pause", "remove_ctb.pull_bag")
    assert msgs[3].params == {"level": "low"} and (msgs[4].action, msgs[4].target) == ("abort", "")
    assert (msgs[5].action, msgs[5].request) == ("place", "")
    assert msgs[5].params == {"object": "restraint", "position": [2.03, -0.2, 1.16], "rpy_deg": [0.0, 0.0, 180.0]}


def test_help_requests_save_the_snapshot_and_close_when_answered(tmp_path):
    db = GroundDB(tmp_path)
    c = db.console()
    assert c.help_requests() == []
    db.down(_help("h1"))
    [h] = c.help_requests()
    assert (h.id, h.element, h.pending) == ("h1", "remove_ctb.press_buckle.check", True)
    assert h.estimates == EST and h.tried[0]["reason"] == "search_exhausted"
    assert h.jpeg_path == tmp_path / "help" / "h1.jpg" and h.jpeg_path.read_bytes() == JPEG
    with pytest.raises(ConsoleError, match="no help request 'h9'"):
        c.retry(request="h9")
    cid = c.retry(request="h1")
    assert c.help_requests() == []
    with pytest.raises(ConsoleError, match="no longer pending"):
        c.adjust("restraint", dz=0.02, request="h1")
    # a refused answer leaves the request pending: the operator can answer again
    db.down(Rejection(cid, "bad_args", "no such help request on board", db.clock.now()))
    assert [x.id for x in c.help_requests()] == ["h1"]
    c.abort(request="h1")
    db.down(Ack(c.pending()[0].id, db.clock.now()))
    assert c.help_requests() == [] and c.help_requests(pending_only=False)[0].answers[-1]["status"] == "accepted"
    # the mission ended after h2 came: no longer pending either
    db.down(_help("h2"))
    db.down(FinalReport("aborted", db.clock.now(), {}))
    assert c.help_requests() == []


def test_the_tree_is_mirrored_from_the_snapshot_and_reports(tmp_path):
    db = GroundDB(tmp_path)
    c = db.console()
    assert c.tree().needs_snapshot
    elements = [("remove_ctb", "remove_ctb", "block", 0), ("remove_ctb.move_to_rack", "move_to_station", "task", 0),
                ("remove_ctb.press_buckle", "recovering_step", "block", 0)]
    early = encode_change(element_id("remove_ctb"), S.RUNNING, 10.0, 10.0, 0)
    db.down(decode(early))  # a change before the snapshot came down
    db.down(snapshot_message(10.0, 2, 0, elements, [], t=10.0))
    for seq, (path, state, t) in enumerate([("remove_ctb", S.RUNNING, 10.0), ("remove_ctb.move_to_rack", S.RUNNING, 10.1),
                                            ("remove_ctb.move_to_rack", S.SUCCEEDED, 19.0),
                                            ("remove_ctb.press_buckle", S.RUNNING, 19.2)]):
        db.down(decode(encode_change(element_id(path), state, t, 10.0, seq)))
    db.down(decode(encode_change(element_id("remove_ctb.move_to_rack"), S.RUNNING, 10.1, 10.0, 1)))  # late copy
    mirror = c.tree()
    assert not mirror.needs_snapshot
    assert {p: n.state for p, n in mirror.nodes.items()} == {
        "remove_ctb": S.RUNNING, "remove_ctb.move_to_rack": S.SUCCEEDED, "remove_ctb.press_buckle": S.RUNNING}
    assert mirror.nodes["remove_ctb.move_to_rack"].t == pytest.approx(19.0)
    result = CliRunner().invoke(app, ["tree", "--run-dir", str(tmp_path), "--no-ask"])
    assert result.exit_code == 0, result.output
    assert "move_to_rack" in result.output and "succeeded" in result.output and "running" in result.output


def test_the_tree_graph_is_laid_out_as_an_outline_with_the_running_step_marked():
    mirror = TreeMirror()
    elements = [("m", "remove_ctb", "block", 1), ("m.a", "x", "block", 1), ("m.a.p", "plan", "task", 1),
                ("m.a.q", "check", "task", 0), ("m.b", "y", "task", 0)]
    mirror.apply(snapshot_message(0.0, 2, 0, elements, [("m.a", "done", "m.b", "start", 0)]))
    graph = mirror.graph()
    positions = {n["id"]: tuple(n["position"]) for n in graph["nodes"]}
    assert len(set(positions.values())) == len(elements)  # no two elements on top of each other
    assert [positions[p][0] for p, *_ in elements] == [0.0, 24.0, 48.0, 48.0, 24.0]  # indented by depth
    assert [positions[p][1] for p, *_ in elements] == sorted(positions[p][1] for p, *_ in elements)  # tree order
    assert {n["id"] for n in graph["nodes"] if n["step"]} == {"m.a.p"}
    assert mirror.running_steps() == {"m.a.p"}


def test_the_graph_draws_a_step_not_yet_started_as_one_row():
    mirror = TreeMirror()
    elements = [("m", "remove_ctb", "block", 1), ("m.a", "x", "block", 1), ("m.a.p", "plan", "task", 1),
                ("m.b", "y", "block", 0), ("m.b.p", "plan", "task", 0), ("m.b.p.q", "z", "task", 0)]
    mirror.apply(snapshot_message(0.0, 2, 0, elements, [("m.a", "done", "m.b", "start", 0),
                                                        ("m.b.p", "done", "m.b.p.q", "start", 0)]))
    graph = mirror.graph()
    assert [n["id"] for n in graph["nodes"]] == ["m", "m.a", "m.a.p", "m.b"]  # m.b idle: its parts hidden
    assert {(e["src"], e["dst"]) for e in graph["edges"]} == {("m", "m.a"), ("m.a", "m.a.p"), ("m", "m.b"),
                                                              ("m.a", "m.b")}
    rows = [n["position"][1] for n in graph["nodes"]]
    assert rows == sorted(rows) and len(set(rows)) == len(rows)


def test_a_new_blocks_tree_ignores_the_changes_of_the_block_before(tmp_path):
    """Teleop runs one Block per step, each numbering its changes from 0: with the snapshot on the
    reports' stream, the changes before it are not applied to the new tree."""
    db = GroundDB(tmp_path)
    elements = [("look", "look", "block", 0), ("look.step", "wait_for_templates", "task", 0)]
    db.down(snapshot_message(0.0, 2, 0, elements, []))
    for seq, state in enumerate([S.RUNNING, S.FAILED, S.ABORTED]):  # the first attempt's changes
        db.down(decode(encode_change(element_id("look.step"), state, 1.0 + seq, 0.0, seq)))
    db.down(snapshot_message(10.0, 2, 0, elements, []))  # the retry: a new Block, same paths
    db.down(decode(encode_change(element_id("look"), S.RUNNING, 10.0, 10.0, 0)))
    mirror = db.console().tree()
    assert mirror.state("look") is S.RUNNING and mirror.state("look.step") is S.IDLE


def test_cli_help_adjust_and_review(tmp_path, monkeypatch):
    db = GroundDB(tmp_path)
    db.down(_help("h1"))
    monkeypatch.setenv("COLUMNS", "250")
    # the CLI's console read its width when the module was first imported (by any earlier test)
    monkeypatch.setattr(ground_cli.out, "_width", 250)
    run = CliRunner().invoke
    shown = run(app, ["help", "--run-dir", str(tmp_path)])
    assert shown.exit_code == 0, shown.output
    assert "h1" in shown.output and "the strap did not move" in shown.output and "search_exhausted" in shown.output
    assert str(tmp_path / "help" / "h1.jpg") in shown.output.replace("\n", "")
    assert "0.610" in shown.output  # the estimate the robot used
    bad = run(app, ["adjust", "restraint", "--dz", "0.2", "--request", "h1", "--run-dir", str(tmp_path), "--no-wait"])
    assert bad.exit_code == 2 and "nothing was sent" in bad.output and _sent(db) == []
    ok = run(app, ["adjust", "restraint", "--dz", "0.02", "--request", "h1", "--run-dir", str(tmp_path), "--no-wait",
                   "--keys", str(db.keys)])
    assert ok.exit_code == 0, ok.output
    [(cid, kind, name, args, _)] = _sent(db)
    assert (kind, name, json.loads(args)["dz"], json.loads(args)["request"]) == ("action", "adjust", 0.02, "h1")
    assert run(app, ["help", "--run-dir", str(tmp_path)]).output.strip() == "no pending help requests"
    # a missing template: the help says how to place it; a negative coordinate parses
    missing = HelpRequest("h2", "remove_ctb.look", "no template for restraint after 20 s",
                          {"missing": ["restraint"], "seen": ["ctb"], "estimates": EST},
                          ["place", "retry", "skip", "abort"], JPEG, 95.0)
    db.down(missing)
    assert "ground place OBJECT --at X,Y,Z" in run(app, ["help", "--run-dir", str(tmp_path)]).output.replace("\n", "")
    bad = run(app, ["place", "restraint", "--at", "2.03,-0.2", "--run-dir", str(tmp_path), "--no-wait"])
    assert bad.exit_code == 2 and "--at: must be a list of 3 numbers, got [2.03, -0.2]" in bad.output, bad.output
    ok = run(app, ["place", "restraint", "--at", "-2.03,-0.2,1.16", "--rpy", "0,0,-90", "--request", "h2",
                   "--run-dir", str(tmp_path), "--no-wait", "--keys", str(db.keys)])
    assert ok.exit_code == 0, ok.output
    placed = json.loads(_sent(db)[-1][3])
    assert (placed["position"], placed["rpy_deg"], placed["request"]) == ([-2.03, -0.2, 1.16], [0.0, 0.0, -90.0], "h2")
    # review: no display here, so it prints the exact command
    (tmp_path / "flight.rrd").write_bytes(b"")
    (tmp_path / "ground.rrd").write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    shown = run(app, ["review", str(tmp_path)])
    assert shown.exit_code == 0
    assert f"rerun {tmp_path}/flight.rrd {tmp_path}/ground.rrd" in shown.output.replace("\n", "")
    assert run(app, ["review", str(tmp_path / "nope")]).exit_code == 2
