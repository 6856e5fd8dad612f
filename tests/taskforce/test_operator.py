"""Operator control: pause/resume keep progress, abort ends everything, retry, skip, autonomy."""

from __future__ import annotations

import pytest

from flight.taskforce import BlockSpec, OperatorError
from shared.operator_vocabulary import AutonomyLevel
from shared.states import ElementState as S
from tests.taskforce.helpers import engine_for, states


def three_counters(ticks: int = 10) -> BlockSpec:
    spec = BlockSpec("job")
    for n in ("a", "b", "c"):
        spec.add(n, "counter", ticks=ticks)
    spec.add("timer", "wait", duration=5.0)
    spec.connect("self.start", "timer.start")
    spec.chain("a", "b", "c").connect("c.done", "self.succeeded")
    return spec


def test_pause_and_resume_continue_where_it_stopped():
    eng, clock, _ = engine_for(three_counters())
    eng.start()
    for _ in range(14):  # a done, b at 4/10
        eng.tick()
        clock.advance(0.1)
    b = eng.by_path["job.b"]
    assert eng.by_path["job.a"].state is S.SUCCEEDED and b.progress == 4
    timer = eng.by_path["job.timer"]
    elapsed = timer.elapsed
    eng.pause("job")
    assert eng.by_path["job"].state is S.PAUSED and b.state is S.PAUSED and timer.state is S.PAUSED
    for _ in range(50):
        eng.tick()
        clock.advance(1.0)  # 50 s pass while paused
    assert b.progress == 4 and abs(timer.elapsed - elapsed) < 1e-9
    eng.resume("job")
    assert b.state is S.RUNNING
    eng.run_until_idle(100, dt=0.1)
    assert eng.outcome == "succeeded"
    assert [eng.by_path[f"job.{n}"].starts for n in "abc"] == [1, 1, 1]  # nothing started over
    assert eng.by_path["job.timer"].state is S.SUCCEEDED


def test_pause_holds_events_until_resume():
    eng, _, _ = engine_for(three_counters(ticks=1))
    # the pause lands while a's done event is being dispatched, before it reaches b
    eng.on_event(lambda ev: ev.source == "job.a" and eng.pause("job"))
    eng.start()
    eng.tick()
    assert eng.by_path["job"].state is S.PAUSED
    for _ in range(5):
        eng.tick()
    assert eng.by_path["job.b"].state is S.IDLE  # the start is held, not lost
    eng.resume("job")
    eng.run_until_idle(20, dt=1.0)
    assert eng.outcome == "succeeded"


def test_pause_a_single_task():
    eng, _, _ = engine_for(three_counters())
    eng.start()
    for _ in range(3):
        eng.tick()
    eng.pause("job.a")
    for _ in range(10):
        eng.tick()
    assert eng.by_path["job.a"].progress == 3 and eng.by_path["job"].state is S.RUNNING
    eng.resume("job.a")
    eng.run_until_idle(100, dt=0.1)
    assert eng.outcome == "succeeded"


def test_abort_leaves_every_element_final():
    eng, _, _ = engine_for(three_counters())
    eng.start()
    for _ in range(5):
        eng.tick()
    eng.abort("job")
    assert eng.outcome == "aborted"
    st = states(eng)
    assert all(eng.by_path[p].state.final for p in st), st
    assert st["job.a"] == "ABORTED" and st["job.c"] == "ABORTED" and st["job.timer"] == "ABORTED"
    assert eng.by_path["job.a"].terminated == [S.ABORTED]  # its on_terminate ran
    assert not eng.busy()


def test_abort_of_a_paused_block_with_a_waiting_watcher():
    spec = BlockSpec("p")
    spec.add("plan", "flaky", fail_times=9).add("w", "plan_watcher", max_failures=2)
    spec.connect("self.start", "w.start").connect("self.start", "plan.start")
    spec.connect("plan.failed", "w.failed").connect("w.replan", "plan.start").connect("plan.done", "self.succeeded")
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(20)
    assert eng.by_path["p"].state is S.PAUSED
    eng.abort("p")
    assert all(el.state.final for el in eng.root.walk()) and eng.pending_help() == []


def test_skip_a_running_element_emits_its_success_outcome():
    eng, _, _ = engine_for(three_counters())
    eng.start()
    eng.tick()
    eng.skip("job.a")
    assert eng.by_path["job.a"].state is S.SKIPPED
    eng.run_until_idle(100, dt=0.1)
    assert eng.by_path["job.b"].state is S.SUCCEEDED and eng.outcome == "succeeded"


def test_retry_a_failed_element():
    spec = BlockSpec("r")
    spec.add("t", "flaky", fail_times=1).add("next", "relay")
    spec.connect("self.start", "t.start").connect("t.done", "next.start").connect("next.done", "self.succeeded")
    eng, _, _ = engine_for(spec)
    eng.start(goal="ctb")
    eng.run_until_idle(10)
    assert eng.by_path["r.t"].state is S.FAILED and eng.outcome is None
    eng.retry("r.t", data={"attempt": 2})
    eng.run_until_idle(10)
    assert eng.outcome == "succeeded" and eng.by_path["r.t"].last_payload["attempt"] == 2


def test_bad_operator_commands_change_nothing():
    eng, _, _ = engine_for(three_counters())
    eng.start()
    eng.tick()
    before = states(eng)
    with pytest.raises(OperatorError, match="cannot resume job: it is RUNNING, not PAUSED"):
        eng.resume("job")
    with pytest.raises(OperatorError, match="no element 'job.nope'"):
        eng.pause("job.nope")
    with pytest.raises(OperatorError, match="no pending help request 'h9'"):
        eng.respond("h9", "retry")
    with pytest.raises(OperatorError, match="no pending confirmation 7"):
        eng.confirm(7)
    with pytest.raises(ValueError, match="unknown autonomy level 'max'"):
        eng.set_autonomy("max")
    assert states(eng) == before
    eng.pause("job")
    eng.resume("job")
    with pytest.raises(OperatorError):
        eng.skip("job.c")  # idle: nothing to skip


def autonomy_block(mark: str) -> BlockSpec:
    spec = BlockSpec("auto")
    spec.add("look", "relay").add("grasp", "counter", ticks=2)
    spec.connect("self.start", "look.start")
    spec.connect("look.done", "grasp.start", autonomy=mark)
    spec.connect("grasp.done", "self.succeeded")
    return spec


def test_autonomy_low_holds_a_marked_transition_until_confirmed():
    eng, _, _ = engine_for(autonomy_block("low"), autonomy="low")
    asked = []
    eng.on_confirm_request(asked.append)
    eng.start()
    for _ in range(20):
        eng.tick()
    grasp = eng.by_path["auto.grasp"]
    assert grasp.starts == 0 and grasp.state is S.WAITING_OPERATOR and eng.outcome is None
    (pc,) = eng.pending_confirmations()
    assert asked == [pc] and pc.describe()["target"] == "auto.grasp.start" and pc.describe()["required"] == "low"
    eng.confirm(pc.id)
    eng.run_until_idle(20)
    assert grasp.starts == 1 and eng.outcome == "succeeded"


def test_autonomy_levels_follow_flexbe():
    # a transition marked 'high' fires at full, waits at high and low; an unmarked one never waits
    for level, waits in (("full", False), ("high", True), ("low", True), ("off", True)):
        eng, _, _ = engine_for(autonomy_block("high"), autonomy=level)
        eng.start()
        eng.run_until_idle(20)
        assert (eng.outcome is None) is waits, level
    eng, _, _ = engine_for(autonomy_block("off"), autonomy="off")
    eng.start()
    eng.run_until_idle(20)
    assert eng.outcome == "succeeded"


def test_raising_the_autonomy_level_releases_held_transitions():
    eng, _, _ = engine_for(autonomy_block("low"), autonomy=AutonomyLevel.LOW)
    eng.start()
    eng.run_until_idle(20)
    assert eng.pending_confirmations()
    eng.set_autonomy("high")
    eng.run_until_idle(20)
    assert eng.outcome == "succeeded" and not eng.pending_confirmations()
