"""The judge on synthetic truth files: each success condition, help, the time limit, e-stops,
and the truth watch that remembers when success first held."""

from __future__ import annotations

import json
import os

import pytest

from scenarios.judge import TruthWatch, judge, read_truth


def truth(**kw):
    base = {"t": 150.0, "objects": {}, "strap_released": True, "bag_out_m": 0.42, "bag_clear": True, "estop": False,
            "estop_reasons": [], "faults": [], "mission_started": 4.0, "bag_in_hand": True, "bag_on_floor": False,
            "bag_dropped": False, "bag_held": True}
    return {**base, **kw}


def test_success_and_success_with_help():
    v = judge(truth(), help_requests=0, time_limit_s=180)
    assert (v.outcome, v.failure_reason, v.task_time_s) == ("success", None, 146.0)
    assert judge(truth(), help_requests=2, time_limit_s=180).outcome == "success_with_help"


@pytest.mark.parametrize("changes, words", [
    ({"strap_released": False}, "strap was not released"),
    ({"bag_out_m": 0.29}, "0.290 m out"),
    ({"bag_clear": False}, "not clear of the rack"),
    ({"estop": True, "estop_reasons": ["joint fault r_joint2"]}, "e-stop: joint fault r_joint2"),
    ({"bag_held": False, "bag_in_hand": False}, "the bag was dropped: it is not in the robot's hand"),
])
def test_each_condition_fails_with_its_reason(changes, words):
    v = judge(truth(**changes), help_requests=0, time_limit_s=180)
    assert v.outcome == "failed" and words in v.failure_reason


def test_a_bag_on_the_floor_fails_with_its_own_reason_whatever_else_holds():
    for changes, words in (
            ({"bag_on_floor": True, "bag_held": False, "bag_dropped": True}, "it is on the floor"),
            ({"bag_on_robot": True, "bag_held": False, "bag_dropped": True, "bag_out_m": 0.1, "bag_clear": False},
             "it lies on the robot, out of its hand"),
            ({"bag_dropped": True, "bag_held": False, "bag_out_m": 0.1, "bag_clear": False},
             "it fell on the floor or the robot during the task")):  # picked up again, or lying elsewhere
        v = judge(truth(**changes), help_requests=0, time_limit_s=180)
        assert (v.outcome, v.failure_reason) == ("failed", f"the bag was dropped: {words}")


def test_time_limit_counts_from_the_mission_start_on_board():
    assert judge(truth(), help_requests=0, time_limit_s=140).failure_reason.startswith("time limit: success after 146.0 s")
    # success first held at 100 s even though the file was last written later
    v = judge(truth(t=400.0), help_requests=0, time_limit_s=140, success_at=100.0)
    assert v.outcome == "success" and v.task_time_s == 96.0
    assert judge(None, help_requests=0, time_limit_s=10).failure_reason == "no truth file from the simulation"


def test_an_estop_the_operator_cleared_is_at_best_success_with_help():
    assert judge(truth(), help_requests=1, time_limit_s=180, estop_seen=True).outcome == "success_with_help"
    assert judge(truth(), help_requests=0, time_limit_s=180, estop_seen=True).failure_reason.startswith(
        "e-stop during the run")
    standing = judge(truth(estop=True, estop_reasons=["joint_fault:r_joint3"]), help_requests=1, time_limit_s=180,
                     estop_seen=True)
    assert standing.outcome == "failed" and standing.failure_reason == "e-stop: joint_fault:r_joint3"


def test_truth_watch_follows_the_file(tmp_path):
    path = tmp_path / "truth.json"
    w = TruthWatch(path)
    assert w.poll() is None
    path.write_text("{half")
    assert w.poll() is None and read_truth(path) is None
    for i, t in enumerate([truth(t=10.0, strap_released=False), truth(t=60.0), truth(t=90.0, bag_out_m=0.5)]):
        path.write_text(json.dumps(t))
        os.utime(path, ns=(i * 10**9 + 10**9, i * 10**9 + 10**9))
        w.poll()
    assert w.success_at == 60.0 and w.last["bag_out_m"] == 0.5 and not w.estop_seen
    path.write_text(json.dumps(truth(t=95.0, estop=True)))
    os.utime(path, ns=(9 * 10**9, 9 * 10**9))
    w.poll()
    assert w.estop_seen
