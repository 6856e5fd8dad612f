"""Flows: linear, the paper's non-linear one (Python and YAML alike), nesting, reuse, timeouts."""

from __future__ import annotations

from pathlib import Path

from flight.taskforce import BlockSpec, Engine, build, load_spec
from shared.states import ElementState as S
from tests.taskforce.helpers import REG, engine_for, states


def nonlinear_python() -> BlockSpec:
    spec = BlockSpec("call_and_return")
    spec.add("x", "caller").add("y", "relay").add("z", "relay").add("w", "relay").add("both", "join", count=2)
    spec.connect("self.start", "both.start")
    spec.connect("self.start", "x.start")
    spec.connect("x.call", "y.start")
    spec.connect("y.done", "x.returned")
    spec.connect("y.failed", "x.returned")
    spec.connect("x.done", "z.start")
    spec.connect("x.done", "w.start")
    spec.connect("x.failed", "self.failed")
    spec.connect("z.done", "both.arrive")
    spec.connect("w.done", "both.arrive")
    spec.connect("both.done", "self.succeeded")
    return spec


def test_linear_flow_runs_in_order():
    spec = BlockSpec("lin")
    for n in "abc":
        spec.add(n, "counter", ticks=2)
    spec.chain("a", "b", "c").connect("c.done", "self.succeeded")
    eng, _, trace = engine_for(spec)
    eng.start()
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded"
    assert [t for t in trace] == [("lin.a", "done"), ("lin.b", "done"), ("lin.c", "done")]
    assert set(states(eng).values()) == {"SUCCEEDED"}


def test_nonlinear_flow_x_calls_y_returns_then_z_and_w(tmp_path: Path):
    yaml_spec = REG.lookup("call_and_return")  # the library's YAML file
    results = []
    for spec in (nonlinear_python(), yaml_spec):
        eng, _, trace = engine_for(spec)
        eng.start()
        eng.run_until_idle(50)
        results.append((eng.outcome, trace, states(eng)))
    (o1, t1, s1), (o2, t2, s2) = results
    assert o1 == o2 == "succeeded"
    assert t1 == t2  # same power: the same events in the same order
    names = [f"{s.rsplit('.', 1)[1]}.{e}" for s, e in t1]
    assert names.index("x.call") < names.index("y.done") < names.index("x.done")
    assert names.index("x.done") < names.index("z.done") and names.index("x.done") < names.index("w.done")
    assert names[-1] == "both.done"
    assert s1 == s2 and set(s1.values()) == {"SUCCEEDED"}


def test_nonlinear_flow_failure_of_y_fails_the_block():
    spec = nonlinear_python()
    spec.children["y"].params = {"outcome": "failed"}
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(50)
    assert eng.outcome == "failed"
    st = states(eng)
    assert st["call_and_return.x"] == "FAILED" and st["call_and_return.z"] == "SKIPPED"
    assert all(eng.by_path[p].state.final for p in st)


def _inner() -> BlockSpec:
    inner = BlockSpec("inner")
    inner.add("t", "counter", ticks=2)
    inner.chain("t").connect("t.done", "self.succeeded")
    return inner


def test_nesting_three_deep_and_block_outcome_is_an_event():
    mid = BlockSpec("mid")
    mid.add("a", _inner()).add("b", "relay")
    mid.connect("self.start", "a.start").connect("a.succeeded", "b.start").connect("b.done", "self.succeeded")
    top = BlockSpec("top")
    top.add("m", mid).add("after", "relay")
    top.connect("self.start", "m.start").connect("m.succeeded", "after.start").connect("after.done", "self.succeeded")
    eng, _, trace = engine_for(top)
    assert "top.m.a.t" in eng.by_path  # three levels of blocks under the root task
    eng.start()
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded"
    assert trace == [("top.m.a.t", "done"), ("top.m.a", "succeeded"), ("top.m.b", "done"),
                     ("top.m", "succeeded"), ("top.after", "done")]


def test_block_reused_twice_inside_another(tmp_path: Path):
    (tmp_path / "step.yaml").write_text(
        "children:\n  work: {type: counter, params: {ticks: $n}}\n"
        "params:\n  n: {type: int, default: 1, range: [1, 100]}\n"
        "subscriptions:\n  - self.start -> work.start\n  - work.done -> self.succeeded\n")
    (tmp_path / "twice.yaml").write_text(
        "children:\n  first: {type: step, params: {n: 2}}\n  second: {type: step, params: {n: 5}}\n"
        "subscriptions:\n  - self.start -> first.start\n  - first.succeeded -> second.start\n"
        "  - second.succeeded -> self.succeeded\n")
    reg = type(REG)(parent=REG)
    reg.add_folder(tmp_path)
    spec = reg.lookup("twice")
    eng = Engine(build(spec, "twice", reg), __import__("shared.clock").clock.ManualClock())
    eng.start()
    ticks = eng.run_until_idle(50)
    assert eng.outcome == "succeeded"
    assert eng.by_path["twice.first.work"].p["ticks"] == 2 and eng.by_path["twice.second.work"].p["ticks"] == 5
    assert eng.by_path["twice.first.work"] is not eng.by_path["twice.second.work"]
    assert eng.by_path["twice.first"].eid != eng.by_path["twice.second"].eid
    assert ticks >= 7


def test_timeout_fails_a_task_and_is_an_event():
    spec = BlockSpec("to")
    spec.add("slow", "wait", duration=10.0, timeout=2.0).add("fallback", "relay")
    spec.connect("self.start", "slow.start")
    spec.connect("slow.timeout", "fallback.start")
    spec.connect("fallback.done", "self.failed")
    spec.connect("slow.done", "self.succeeded")
    eng, clock, trace = engine_for(spec)
    eng.start()
    eng.run_until_idle(100, dt=0.1)
    assert ("to.slow", "timeout") in trace
    assert eng.by_path["to.slow"].state is S.FAILED and eng.outcome == "failed"
    assert 2.0 <= clock.now() <= 2.3


def test_block_timeout_ends_children():
    spec = BlockSpec("outer")
    spec.add("inner", _inner(), timeout=1.0)
    spec.children["inner"].type.children["t"].params = {"ticks": 1000}
    spec.connect("self.start", "inner.start").connect("inner.timeout", "self.failed")
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(100, dt=0.1)
    assert eng.outcome == "failed"
    assert eng.by_path["outer.inner"].state is S.FAILED
    assert eng.by_path["outer.inner.t"].state is S.ABORTED


def test_a_task_that_raises_fails_without_stopping_the_engine():
    from flight.taskforce import Task

    class Boom(Task):
        outcomes = ("done", "failed")

        def update(self):
            raise RuntimeError("sensor gone")

    spec = BlockSpec("b")
    spec.add("boom", Boom)
    spec.connect("self.start", "boom.start").connect("boom.failed", "self.failed")
    eng, _, _ = engine_for(spec)
    eng.start()
    eng.run_until_idle(10)
    assert eng.outcome == "failed" and eng.by_path["b.boom"].state is S.FAILED


def test_ticks_are_deterministic():
    runs = []
    for _ in range(2):
        eng, _, trace = engine_for(nonlinear_python())
        eng.start()
        eng.run_until_idle(50)
        runs.append(trace)
    assert runs[0] == runs[1]


def test_library_lookup_by_name_lists_tasks_and_blocks():
    names = REG.names()
    for n in ("relay", "wait", "join", "caller", "plan_watcher", "execute_watcher", "verify_watcher",
              "supervised_step", "call_and_return", "flaky"):
        assert n in names
    described = {d["name"]: d for d in REG.describe()}
    assert described["plan_watcher"]["kind"] == "task"
    assert {"name": "max_failures", "type": "int", "default": 5, "range": (1, 100)} in described["plan_watcher"]["params"]
    assert described["supervised_step"]["kind"] == "block"
    assert load_spec(Path(__file__).parents[2] / "flight/taskforce/library/supervised_step.yaml", REG).name == "supervised_step"
