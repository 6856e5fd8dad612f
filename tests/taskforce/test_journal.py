"""Crash (SIGKILL) and resume from the journal: no Task that is unsafe to repeat runs twice."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flight.taskforce import Engine, build, read_journal
from flight.taskforce.restore import INTERRUPTED
from shared.clock import ManualClock
from shared.states import ElementState as S
from tests.taskforce.crash_worker import crash_spec
from tests.taskforce.helpers import REG, engine_for

ROOT = Path(__file__).resolve().parents[2]


def _run_until_started(journal: Path, log: Path, slow: str) -> None:
    """Start the worker, wait until ``slow`` has started, SIGKILL it mid-block."""
    proc = subprocess.Popen([sys.executable, "-m", "tests.taskforce.crash_worker", str(journal), str(log), slow],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if log.exists() and f"crash_block.{slow} start" in log.read_text():
                break
            if proc.poll() is not None:
                raise AssertionError(f"worker died: {proc.stderr.read().decode()}")
            time.sleep(0.01)
        else:
            raise AssertionError("the worker never reached the slow step")
        time.sleep(0.05)  # let it tick the slow step a few times
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)
    assert proc.returncode == -signal.SIGKILL


def _restore(journal: Path, log: Path, slow: str) -> Engine:
    # the restarted flight process builds the same (fast) tree and restores it from the journal
    return Engine.restore(build(crash_spec(str(log), "none"), "crash_block", REG), ManualClock(100.0), journal)


@pytest.mark.slow
def test_sigkill_mid_block_unsafe_task_is_not_run_again(tmp_path: Path):
    journal, log = tmp_path / "journal.jsonl", tmp_path / "side_effects.log"
    _run_until_started(journal, log, "s3")
    assert log.read_text().splitlines() == [f"crash_block.s{i} start" for i in (1, 2, 3)]
    eng = _restore(journal, log, "s3")
    asked = eng.pending_help()
    assert [eng.by_path[f"crash_block.s{i}"].state for i in range(1, 6)] == [
        S.SUCCEEDED, S.SUCCEEDED, S.WAITING_OPERATOR, S.IDLE, S.IDLE]
    (req,) = asked
    assert req.element == "crash_block.s3" and req.reason == INTERRUPTED
    assert "not safe to repeat" in req.context["tried"] and set(req.responses) == {"retry", "skip", "abort"}
    eng.run_until_idle(100)
    assert log.read_text().count("crash_block.s3 start") == 1  # waiting, not re-run
    eng.respond(req.id, "skip")  # the operator saw the bag was out already
    eng.run_until_idle(100)
    assert eng.outcome == "succeeded"
    assert log.read_text().splitlines() == [f"crash_block.s{i} start" for i in (1, 2, 3, 4, 5)]
    # the journal goes on in the same file: a second restore sees the finished run
    again = Engine.restore(build(crash_spec(str(log), "none"), "crash_block", REG), ManualClock(200.0), journal)
    assert again.root.state is S.SUCCEEDED and again.pending_help() == [] and not again.busy()


@pytest.mark.slow
def test_sigkill_during_a_repeat_safe_task_restarts_it_without_asking(tmp_path: Path):
    journal, log = tmp_path / "journal.jsonl", tmp_path / "side_effects.log"
    _run_until_started(journal, log, "s2")
    eng = _restore(journal, log, "s2")
    assert eng.pending_help() == []
    assert eng.by_path["crash_block.s1"].state is S.SUCCEEDED and eng.by_path["crash_block.s2"].state is S.RUNNING
    eng.run_until_idle(100)
    assert eng.outcome == "succeeded"
    lines = log.read_text().splitlines()
    assert lines.count("crash_block.s1 start") == 1 and lines.count("crash_block.s2 start") == 2
    assert lines.count("crash_block.s3 start") == 1


def test_journal_records_events_states_and_help(tmp_path: Path):
    from tests.taskforce.test_watchers import plan_block

    journal = tmp_path / "j.jsonl"
    eng, _, _ = engine_for(plan_block(fail_times=5), journal=journal)
    eng.start()
    eng.run_until_idle(50)
    kinds = [r["k"] for r in read_journal(journal)]
    assert kinds[0] == "hdr" and "st" in kinds and "ev" in kinds and "dl" in kinds and kinds.count("help") == 1
    # restore in-process: the paused block and the waiting watcher's request survive
    eng2 = Engine.restore(build(plan_block(fail_times=0), "affordance_task", REG), ManualClock(), journal)
    assert eng2.by_path["affordance_task"].state is S.PAUSED
    (req,) = eng2.pending_help()
    assert req.asker == "affordance_task.watcher" and eng2.by_path["affordance_task.watcher"].memory["failures"] == 5
    eng2.respond(req.id, "retry")
    eng2.run_until_idle(50)
    assert eng2.outcome == "succeeded"


def test_a_torn_last_line_is_ignored_and_a_foreign_journal_refused(tmp_path: Path):
    journal = tmp_path / "j.jsonl"
    spec = crash_spec(str(tmp_path / "log"), "s2")
    eng = Engine(build(spec, "crash_block", REG), ManualClock(), journal=journal)
    eng.start()
    for _ in range(4):
        eng.tick()
    eng.journal.close()
    with open(journal, "ab") as f:
        f.write(b'{"k":"st","p":"crash_bl')
    restored = Engine.restore(build(spec, "crash_block", REG), ManualClock(), journal)
    assert restored.by_path["crash_block.s2"].state is S.RUNNING
    from tests.taskforce.test_watchers import plan_block

    with pytest.raises(ValueError, match="different tree"):
        Engine.restore(build(plan_block(0), "affordance_task", REG), ManualClock(), journal)


def test_restore_keeps_autonomy_holds_and_operator_retry_reruns_an_interrupted_task(tmp_path: Path):
    from tests.taskforce.test_operator import autonomy_block

    journal = tmp_path / "a.jsonl"
    eng, _, _ = engine_for(autonomy_block("low"), journal=journal, autonomy="low")
    eng.start()
    eng.run_until_idle(20)
    assert eng.pending_confirmations()
    eng2 = Engine.restore(build(autonomy_block("low"), "auto", REG), ManualClock(), journal)  # the first one "died"
    assert eng2.autonomy.name == "LOW" and eng2.by_path["auto.grasp"].state is S.WAITING_OPERATOR
    (pc,) = eng2.pending_confirmations()
    eng2.confirm(pc.id)
    eng2.run_until_idle(20)
    assert eng2.outcome == "succeeded"

    log, journal = tmp_path / "log", tmp_path / "b.jsonl"
    spec = crash_spec(str(log), "s3")
    eng3 = Engine(build(spec, "crash_block", REG), ManualClock(), journal=journal)
    eng3.start()
    for _ in range(12):
        eng3.tick()
    assert eng3.by_path["crash_block.s3"].state is S.RUNNING
    eng4 = Engine.restore(build(crash_spec(str(log), "none"), "crash_block", REG), ManualClock(), journal)
    (req,) = eng4.pending_help()
    eng4.respond(req.id, "retry")  # the operator decides it is safe after all
    eng4.run_until_idle(50)
    assert eng4.outcome == "succeeded" and log.read_text().count("crash_block.s3 start") == 2


def test_a_watcher_restored_after_a_crash_keeps_counting(tmp_path: Path):
    """Its failures are journaled and a restart is no fresh budget: two failures before the
    crash and one after reach its limit of three and ask."""
    from tests.taskforce.test_watchers import plan_block

    journal = tmp_path / "j.jsonl"
    eng, _, _ = engine_for(plan_block(fail_times=2, max_failures=3), journal=journal)
    eng.start()
    eng.run_until_idle(50)
    lines = journal.read_bytes().splitlines(keepends=True)
    cut = next(i for i, line in enumerate(lines) if b'"n":"replan"' in line and b'"attempt":3' in line)
    journal.write_bytes(b"".join(lines[: cut + 1]))  # SIGKILL after the second failure's replan
    eng2 = Engine.restore(build(plan_block(fail_times=1, max_failures=3), "affordance_task", REG), ManualClock(), journal)
    eng2.run_until_idle(50)
    (req,) = eng2.pending_help()
    assert req.context["failures"] == 3 and len(req.context["tried"]) == 3
