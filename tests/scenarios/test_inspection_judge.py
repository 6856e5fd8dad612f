"""The inspect-rack judge against the world's truth, and the table the ground shows of the
flight's report: every slot right (bag or not), each bag's position within tolerance."""

from __future__ import annotations

from ground.inspection import COLUMNS, inspection_rows, inspection_table
from scenarios.judge import inspection_errors, judge_inspection

SLOTS = ["lower-left", "lower-middle", "upper-left"]
TRUTH = {"t": 90.0, "mission_started": 10.0, "estop": False,
         "slot_bags": {"lower-left": [2.175, 0.87, 1.21], "upper-left": [2.17, 0.86, 1.86]}}


def _row(position: list[float]) -> dict:
    return {"bag": "bag_x", "position": position, "yaw_deg": 180.0, "sightings": 9, "samples": 8, "spread_mm": 0.4}


def _final(table: dict, outcome: str = "succeeded") -> dict:
    return {"outcome": outcome, "t": 85.0, "figures": {"inspection": table}}


GOOD = {"lower-left": _row([2.176, 0.871, 1.209]), "lower-middle": {"bag": None}, "upper-left": _row([2.176, 0.86, 1.86])}


def test_a_report_that_matches_the_world_succeeds_in_its_task_time() -> None:
    assert inspection_errors(GOOD, TRUTH["slot_bags"], SLOTS) == []
    verdict = judge_inspection(TRUTH, _final(GOOD), SLOTS, help_requests=0, time_limit_s=300.0)
    assert (verdict.outcome, verdict.task_time_s) == ("success", 75.0)
    assert judge_inspection(TRUTH, _final(GOOD), SLOTS, help_requests=1, time_limit_s=300.0).outcome == "success_with_help"
    assert judge_inspection(TRUTH, _final(GOOD), SLOTS, help_requests=0, time_limit_s=60.0).outcome == "failed"


def test_missed_phantom_off_and_uninspected_slots_are_each_named() -> None:
    wrong = {"lower-left": {"bag": None}, "lower-middle": _row([2.175, 0.0, 1.21]), "upper-left": _row([2.17, 0.86, 1.885])}
    assert inspection_errors(wrong, TRUTH["slot_bags"], SLOTS) == [
        "lower-left: a bag missed", "lower-middle: a phantom bag (bag_x)",
        "upper-left: the bag reported 2.5 cm from where it is"]
    assert inspection_errors({}, TRUTH["slot_bags"], SLOTS[:1]) == ["lower-left: not inspected"]
    near = {**GOOD, "upper-left": _row([2.17, 0.86, 1.872])}  # 1.2 cm off: over the 1 cm
    assert inspection_errors(near, TRUTH["slot_bags"], SLOTS) == ["upper-left: the bag reported 1.2 cm from where it is"]
    verdict = judge_inspection(TRUTH, _final(wrong), SLOTS, help_requests=0, time_limit_s=300.0)
    assert verdict.outcome == "failed" and "a bag missed" in (verdict.failure_reason or "")
    assert judge_inspection(TRUTH, _final(GOOD, "failed"), SLOTS, help_requests=0, time_limit_s=None).outcome == "failed"
    assert judge_inspection({**TRUTH, "estop": True}, _final(GOOD), SLOTS, help_requests=0,
                            time_limit_s=None).failure_reason == "e-stop"


def test_the_ground_shows_the_report_as_a_table_one_row_per_slot() -> None:
    shuffled = {"upper-left": {**GOOD["upper-left"], "position": "bad"}, "lower-middle": GOOD["lower-middle"],
                "lower-left": GOOD["lower-left"]}  # as the wire carries it: a map, in no order of ours
    rows = inspection_rows({"inspection": shuffled})
    assert [r[0] for r in rows] == ["lower-left", "lower-middle", "upper-left"]
    assert rows[0] == ("lower-left", "bag_x", "2.176", "0.871", "1.209", "180.0", "9", "8", "0.4")
    assert rows[1][1] == "no bag seen" and rows[2][2:5] == ("?", "?", "?")
    table = inspection_table({"inspection": GOOD})
    assert table is not None and [c.header for c in table.columns] == list(COLUMNS) and table.row_count == 3
    assert inspection_table({"mode": "mission"}) is None
