"""The scripted operator's decisions on synthetic help requests, its response time, and its
answers going out signed through the same Console as the CLI's."""

from __future__ import annotations

import numpy as np
import pytest

from ground.help import HelpInfo
from scenarios.operator_model import MAX_RETRIES, ScriptedOperator, decide, draw_response_time
from scenarios.scenario_file import OperatorModel, ResponseTime
from shared.protocol import HelpRequest, OperatorAction, Rejection, decode
from tests.ground.helpers import GroundDB

TRUE = {"restraint": {"position": [0.60, -0.10, 1.05], "quaternion": [1, 0, 0, 0]},
        "ctb": {"position": [0.70, 0.10, 1.10], "quaternion": [1, 0, 0, 0]}}
TRUTH = {"objects": TRUE}


def info(reason: str, estimates: dict, responses=("retry", "skip", "adjust", "abort"), element="remove_ctb.press_buckle.check",
         **ctx) -> HelpInfo:
    return HelpInfo("h1", element, reason, {"estimates": estimates, **ctx}, list(responses), 50.0, 51.3, 1)


def est(obj: str, dz: float = 0.0, dy: float = 0.0) -> dict:
    x, y, z = TRUE[obj]["position"]
    return {obj: {"position": [x, y + dy, z + dz]}}


def run(h, *, offsets=None, retries=0, error=(0.0, 0.0, 0.0), interactions=0, max_interactions=3):
    return decide(h, TRUTH, offsets=offsets or {}, retries=retries, error=np.array(error), interactions=interactions,
                  max_interactions=max_interactions)


def test_a_template_2cm_low_gets_an_adjust_of_the_true_offset_with_a_persons_error():
    d = run(info("search_exhausted: the restraint did not move", est("restraint", dz=-0.02)), error=(0.001, -0.002, 0.003))
    assert d.action == "adjust" and d.params["object"] == "restraint"
    assert (d.params["dx"], d.params["dy"], d.params["dz"]) == pytest.approx((0.001, -0.002, 0.023))
    # the robot's estimate already includes the operator's earlier offset: the new one adds to it
    d2 = run(info("missed again", est("restraint", dz=-0.01)), offsets={"restraint": np.array([0.0, 0.0, 0.015])})
    assert d2.action == "adjust" and d2.params["dz"] == pytest.approx(0.025)
    assert run(info("missed", est("restraint", dz=-0.005))).action == "retry"  # 5 mm: not visible, so no adjust


def test_planning_trouble_without_a_visible_error_is_retried_then_aborted():
    h = info("5 failed plans of m.press_buckle.plan: no_plan", est("restraint", dz=0.002),
             element="remove_ctb.press_buckle.plan")
    assert run(h).action == "retry"
    assert run(h, retries=MAX_RETRIES - 1).action == "retry"
    assert run(h, retries=MAX_RETRIES).action == "abort"
    assert run(info("no template for ctb after 20 s", {}, responses=("retry", "skip", "abort"))).action == "retry"
    # no adjust offered: never adjusts, whatever it sees
    assert run(info("missed", est("restraint", dz=-0.03), responses=("retry", "abort"))).action == "retry"
    # a bag that moved too little is not a template error to correct: its check is retried
    moved = info("2 failed checks: not_moved", est("ctb", dy=0.04), element="remove_ctb.pull_bag.check")
    assert run(moved).action == "retry"


def test_an_object_without_a_template_is_placed_where_the_snapshot_shows_it(tmp_path):
    turned = {"objects": {**TRUE, "restraint": {**TRUE["restraint"], "quaternion": [0.0, 0.0, 0.0, 1.0]}}}
    h = info("no template for restraint after 20 s", {}, responses=("place", "retry", "skip", "abort"),
             element="remove_ctb.look", missing=["restraint"], seen=["ctb"])
    h.jpeg_path = tmp_path / "h1.jpg"
    d = decide(h, turned, offsets={}, retries=0, error=np.array([0.002, -0.001, 0.003]), interactions=0,
               max_interactions=3)
    assert d.action == "place" and d.params["object"] == "restraint"
    assert d.params["position"] == pytest.approx([0.602, -0.101, 1.053])
    assert d.params["rpy_deg"] == pytest.approx([0.0, 0.0, 180.0])  # read to the nearest degree
    # no snapshot (a blind camera): nothing to place it by, so look again
    h.jpeg_path = None
    assert run(h).action == "retry"
    # not offered: never placed
    h.jpeg_path = tmp_path / "h1.jpg"
    h.responses = ["retry", "skip", "abort"]
    assert run(h).action == "retry"


def test_a_check_that_cannot_see_its_object_is_answered_from_the_snapshot(tmp_path):
    # the reference: where the restraint was; 6 cm away now (released), or still there
    h = info("restraint not seen by perception (its template is the operator's): did it move?", est("restraint", dy=0.06),
             responses=("skip", "retry", "abort"), unobserved="restraint", min_move_m=0.05)
    h.jpeg_path = tmp_path / "h1.jpg"
    assert run(h).action == "skip"
    still = info("restraint not seen by perception (its template is the operator's): did it move?", est("restraint", dy=0.01),
                 responses=("skip", "retry", "abort"), unobserved="restraint", min_move_m=0.05)
    still.jpeg_path = tmp_path / "h2.jpg"
    assert run(still).action == "retry"
    assert run(still, retries=MAX_RETRIES).action == "abort"


def test_faults_abort_and_so_does_a_spent_operator():
    assert run(info("execution fault: e-stop", {})).action == "abort"
    assert run(info("3 failed executions", {}, tried=[{"reason": "unexpected_force"}])).action == "abort"
    assert run(info("missed", est("restraint", dz=-0.02)), interactions=3, max_interactions=3).action == "abort"
    far = run(info("missed", est("restraint", dz=-0.12)))
    assert far.action == "abort" and "too far" in far.why


def test_a_bag_over_one_arms_payload_is_left_for_the_crew_never_retried():
    h = info("1 failed executions of remove_ctb.finish_lift.execute: over_payload", est("ctb"),
             element="remove_ctb.finish_lift.execute")
    d = run(h)
    assert d.action == "abort" and "one arm" in d.why


def test_response_times():
    rng = np.random.default_rng(1)
    assert draw_response_time(ResponseTime("fixed", {"value": 7.5}), rng) == 7.5
    draws = [draw_response_time(ResponseTime("lognormal", {"median": 20.0, "sigma": 0.4}), rng) for _ in range(4000)]
    assert np.median(draws) == pytest.approx(20.0, rel=0.05) and min(draws) > 0
    assert draw_response_time(ResponseTime("normal", {"mean": -5.0, "std": 0.1}), rng) == 0.0
    u = [draw_response_time(ResponseTime("uniform", {"low": 2.0, "high": 3.0}), rng) for _ in range(100)]
    assert 2.0 <= min(u) and max(u) <= 3.0


def test_the_operator_answers_after_its_response_time_through_the_console(tmp_path):
    db = GroundDB(tmp_path)
    model = OperatorModel(ResponseTime("fixed", {"value": 12.0}), correction_error_mm=2.0, max_interactions=3)
    op = ScriptedOperator(db.console(), model, db.clock, truth=lambda: TRUTH, seed=3)
    assert op.poll() == []
    x, y, z = TRUE["restraint"]["position"]
    db.down(HelpRequest("h1", "remove_ctb.press_buckle.check", "search_exhausted", {
        "estimates": {"restraint": {"position": [x, y, z - 0.02]}}}, ["retry", "skip", "adjust", "abort"], None, 99.0))
    assert op.poll() == [] and op.interactions == 0
    db.clock.advance(11.9)
    assert op.poll() == []
    db.clock.advance(0.2)
    [cid] = op.poll()
    assert op.interactions == 1 and op.poll() == []  # answered once
    [(payload,)] = db.store.conn.execute("SELECT payload FROM commands").fetchall()
    action = decode(payload)
    assert isinstance(action, OperatorAction) and action.id == cid and action.mac  # signed
    assert (action.action, action.request, action.params["object"]) == ("adjust", "h1", "restraint")
    assert abs(action.params["dz"] - 0.02) < 0.008 and abs(action.params["dx"]) < 0.008  # a few mm of error
    assert op.decisions[0]["waited_s"] == pytest.approx(12.1)


ESTOP = {"faults": ["joint_fault:r_joint3"], "interrupted": ["remove_ctb.press_buckle.execute"]}


def test_an_estop_is_reset_or_aborted_as_the_model_says():
    h = info("estop", {}, responses=("reset", "abort"), element="remove_ctb.press_buckle.execute", **ESTOP)
    d = run(h)
    assert d.action == "reset" and "joint_fault:r_joint3" in d.why
    paper = decide(h, TRUTH, offsets={}, retries=0, error=np.zeros(3), interactions=0, max_interactions=3,
                   estop_response="abort")
    assert paper.action == "abort"
    assert run(h, interactions=3).action == "abort"  # a spent operator stops, e-stop or not


def test_a_refused_reset_is_answered_again_after_another_look(tmp_path):
    db = GroundDB(tmp_path)
    op = ScriptedOperator(db.console(), OperatorModel(ResponseTime("fixed", {"value": 5.0})), db.clock,
                          truth=lambda: TRUTH, seed=1)
    db.down(HelpRequest("estop1", "remove_ctb.press_buckle.execute", "estop", ESTOP, ["reset", "abort"], None, 99.0))
    db.clock.advance(5.1)
    [first] = op.poll()
    assert op.poll() == []  # in flight: not answered twice
    db.down(Rejection(first, "failed", "cannot reset: fault cause still present (joint_fault:r_joint3)", 106.0))
    assert op.poll() == []  # looks again before answering again
    db.clock.advance(5.1)
    [second] = op.poll()
    actions = [decode(p) for (p,) in db.store.conn.execute("SELECT payload FROM commands ORDER BY rowid")]
    assert [(a.action, a.request) for a in actions] == [("reset", "estop1"), ("reset", "estop1")]
    assert second != first and op.interactions == 2
