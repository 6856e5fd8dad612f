"""Watchers: replan, retry, verify; exactly one help request when corrections run out."""

from __future__ import annotations

from flight.taskforce import BlockSpec
from shared.states import ElementState as S
from tests.taskforce.helpers import engine_for, states


def plan_block(fail_times: int, max_failures: int = 5) -> BlockSpec:
    spec = BlockSpec("affordance_task")
    spec.add("plan", "flaky", fail_times=fail_times)
    spec.add("watcher", "plan_watcher", max_failures=max_failures)
    spec.add("execute", "counter", ticks=3)
    spec.connect("self.start", "watcher.start")
    spec.connect("self.start", "plan.start")
    spec.connect("plan.failed", "watcher.failed")
    spec.connect("plan.done", "watcher.succeeded")
    spec.connect("watcher.replan", "plan.start")
    spec.connect("plan.done", "execute.start")
    spec.connect("execute.done", "self.succeeded")
    return spec


def test_failed_plans_are_replanned_without_help():
    eng, _, trace = engine_for(plan_block(fail_times=4))
    eng.start()
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded"
    assert eng.by_path["affordance_task.plan"].starts == 5
    assert trace.count(("affordance_task.watcher", "replan")) == 4
    assert eng.pending_help() == []


def test_five_failed_plans_pause_the_block_raise_one_help_request_and_retry_clears_it():
    eng, _, trace = engine_for(plan_block(fail_times=5))
    raised = []
    eng.on_help_request(raised.append)
    eng.start()
    eng.run_until_idle(50)
    plan = eng.by_path["affordance_task.plan"]
    assert plan.starts == 5
    assert len(raised) == 1 and eng.pending_help() == raised
    req = raised[0]
    assert req.element == "affordance_task.plan" and req.asker == "affordance_task.watcher"
    assert "5 failed plans" in req.reason and "no_plan" in req.reason
    assert len(req.context["tried"]) == 5 and req.context["estimates"] == {"z": 0.91}
    assert set(req.responses) == {"retry", "skip", "adjust", "abort"}
    assert eng.by_path["affordance_task"].state is S.PAUSED
    assert eng.by_path["affordance_task.watcher"].state is S.WAITING_OPERATOR
    for _ in range(20):  # nothing moves while it waits
        eng.tick()
    assert plan.starts == 5 and len(raised) == 1
    eng.respond(req.id, "retry")  # the sixth plan succeeds
    eng.run_until_idle(50)
    assert plan.starts == 6
    assert eng.outcome == "succeeded" and eng.pending_help() == [] and len(raised) == 1
    assert set(states(eng).values()) == {"SUCCEEDED"}


def test_adjust_and_resume_carries_the_operators_data():
    spec = plan_block(fail_times=5)
    spec.add("apply_offset", "relay")  # stands for the Task that moves the affordance template
    spec.connect("watcher.adjust", "apply_offset.start")
    eng, _, trace = engine_for(spec)
    eng.start()
    eng.run_until_idle(50)
    req = eng.pending_help()[0]
    eng.respond(req.id, "adjust", {"dz": 0.02})
    eng.run_until_idle(50)
    assert trace.index(("affordance_task.watcher", "adjust")) < trace.index(("affordance_task.watcher", "replan"), 8)
    assert eng.by_path["affordance_task.apply_offset"].start_event.payload == {"dz": 0.02}
    assert eng.by_path["affordance_task.plan"].last_payload["dz"] == 0.02
    assert eng.outcome == "succeeded"


def test_skip_response_skips_the_failing_element_and_the_flow_goes_on():
    eng, _, _ = engine_for(plan_block(fail_times=100))
    eng.start()
    eng.run_until_idle(50)
    eng.respond(eng.pending_help()[0].id, "skip")
    eng.run_until_idle(50)
    assert eng.by_path["affordance_task.plan"].state is S.SKIPPED
    assert eng.by_path["affordance_task.execute"].state is S.SUCCEEDED and eng.outcome == "succeeded"


def test_abort_response_leaves_everything_final():
    eng, _, _ = engine_for(plan_block(fail_times=100))
    eng.start()
    eng.run_until_idle(50)
    eng.respond(eng.pending_help()[0].id, "abort")
    eng.run_until_idle(50)
    assert eng.outcome == "aborted"
    assert all(el.state.final for el in eng.root.walk())
    assert eng.pending_help() == []


def test_execute_watcher_retries_then_asks():
    spec = BlockSpec("exec_block")
    spec.add("execute", "flaky", fail_times=3, reason="tracking_error")
    spec.add("watcher", "execute_watcher", max_retries=2)
    spec.connect("self.start", "watcher.start").connect("self.start", "execute.start")
    spec.connect("execute.failed", "watcher.failed").connect("watcher.retry", "execute.start")
    spec.connect("execute.done", "self.succeeded")
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(50)
    assert eng.by_path["exec_block.execute"].starts == 3  # first try + 2 retries
    (req,) = eng.pending_help()
    assert "3 failed executions" in req.reason and "tracking_error" in req.reason
    eng.respond(req.id, "retry")
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded" and eng.by_path["exec_block.execute"].starts == 4


def test_verify_pattern_redoes_the_action_once_then_asks():
    spec = BlockSpec("release")
    spec.add("action", "counter", ticks=2)
    spec.add("check", "flaky", fail_times=2, reason="restraint still latched")
    spec.add("verify", "verify_watcher")
    spec.connect("self.start", "verify.start").connect("self.start", "action.start")
    spec.connect("action.done", "check.start")
    spec.connect("check.failed", "verify.failed").connect("verify.retry", "action.start")
    spec.connect("check.done", "verify.succeeded").connect("check.done", "self.succeeded")
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(50)
    assert eng.by_path["release.action"].starts == 2  # the action, then one retry
    (req,) = eng.pending_help()
    assert req.element == "release.check" and "restraint still latched" in req.reason
    eng.respond(req.id, "retry")
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded" and eng.by_path["release.action"].starts == 3


def test_library_supervised_step_with_parameterised_types():
    from tests.taskforce.helpers import REG
    from flight.taskforce import build, Engine
    from shared.clock import ManualClock

    spec = REG.lookup("supervised_step")
    block = build(spec, "step", REG, {"plan_type": "flaky", "plan_params": {"fail_times": 5}})
    eng = Engine(block, ManualClock())
    eng.start()
    eng.run_until_idle(50)
    (req,) = eng.pending_help()
    assert req.element == "step.plan" and eng.by_path["step"].state is S.PAUSED
    eng.respond(req.id, "skip")  # the watchers skip the whole step
    eng.run_until_idle(50)
    assert eng.by_path["step"].state is S.SKIPPED and eng.outcome == "succeeded"
    assert all(el.state.final for el in eng.root.walk())


def test_library_supervised_step_undoes_before_it_redoes_a_failed_check():
    from tests.taskforce.helpers import REG
    from flight.taskforce import build, Engine
    from shared.clock import ManualClock

    spec = REG.lookup("supervised_step")
    block = build(spec, "step", REG, {"plan_type": "flaky", "check_type": "flaky", "check_params": {"fail_times": 1},
                                      "undo_type": "flaky", "undo_params": {"fail_times": 1}})
    eng = Engine(block, ManualClock())
    eng.start()
    eng.run_until_idle(50)
    # the check failed once: undone (that failed, counted as an execution's failure: replanned),
    # then redone, and the check passed
    assert eng.outcome == "succeeded", [(e.path, e.state) for e in eng.root.walk()]
    assert eng.by_path["step.undo"].starts == 1 and eng.by_path["step.check"].starts == 2
    assert eng.by_path["step.plan"].starts == 2 and not eng.pending_help()
