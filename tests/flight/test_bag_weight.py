"""Whether a hefted bag may be hung on two hooks (`check_bag_weight`): by the weight its heft
recorded in the step memory, against the Block's limit for a bag of its height; a bag the heft
could not weigh (the hand alone bore more than one arm may carry) is over; one never weighed
fails. The weighing goes through the journal like the rest of the step memory."""

from __future__ import annotations

from pathlib import Path

import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.task_library.memory import StepMemory, Weighing
from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from flight.taskforce.journal import read_journal
from shared.clock import ManualClock


def _check(memory: StepMemory, max_n: float, journal: Path | None = None) -> tuple[str, dict]:
    spec = BlockSpec("fits")
    spec.add("check", "check_bag_weight", max_n=max_n)
    spec.connect("self.start", "check.start")
    for outcome in ("within", "over", "failed"):
        spec.connect(f"check.{outcome}", "self.succeeded")
    engine = Engine(build(spec, "fits", REGISTRY), ManualClock(), memory=memory, journal=journal)
    ends: list = []
    engine.on_event(lambda ev: ends.append(ev) if ev.source == "fits.check" and ev.name != "start" else None)
    engine.start()
    engine.run_until_idle(20)
    (end,) = [e for e in ends if e.name in ("within", "over", "failed")]
    return end.name, dict(end.payload)


@pytest.mark.parametrize("weight_n, max_n, verdict", [(93.4, 95.0, "within"), (104.8, 95.0, "over"),
                                                      (104.8, 115.0, "within"), (123.3, 115.0, "over")])
def test_a_weighed_bag_is_within_or_over_the_limit_for_its_height(weight_n: float, max_n: float, verdict: str) -> None:
    memory = StepMemory()
    memory.weighed("ctb", Weighing(weight_n, 60.0))
    outcome, payload = _check(memory, max_n)
    assert outcome == verdict and payload["weight_n"] == weight_n, payload


def test_a_bag_the_heft_could_not_weigh_is_over() -> None:
    memory = StepMemory()
    memory.weighed("ctb", Weighing(None, 85.2))
    outcome, payload = _check(memory, 115.0)
    assert outcome == "over" and payload["load_n"] == 85.2 and "not weighed" in payload["detail"], payload


def test_a_bag_never_weighed_fails() -> None:
    outcome, payload = _check(StepMemory(), 115.0)
    assert outcome == "failed" and payload["reason"] == "no_weight", payload


def test_the_weighing_is_journaled_and_restored(tmp_path: Path) -> None:
    journal = tmp_path / "taskforce.jsonl"
    memory = StepMemory()
    _check(memory, 115.0, journal)  # an engine journals its memory's changes from here on
    memory.weighed("ctb", Weighing(101.5, 62.0))
    restored = StepMemory()
    for rec in read_journal(journal):
        if rec["k"] == "smem":
            restored.apply(rec["v"])
    assert restored.weighing("ctb") == Weighing(101.5, 62.0)
    again = StepMemory()
    for change in restored.snapshot():
        again.apply(change)
    assert again.weighing("ctb") == Weighing(101.5, 62.0)
    with pytest.raises(ValueError, match="weighing of 'ctb'"):
        again.apply({"weighed": "ctb", "weight_n": "heavy"})
