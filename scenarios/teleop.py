"""The teleoperation baseline: the same task commanded step by step from the ground.

Where supervisory control sends one command and answers the odd help request, a teleoperator
sends each step (``step NAME``), waits for its ``step_done`` and the snapshot that follows it,
looks (the operator model's response time), and sends the next; a failed step (an action and
its check) is tried again up to twice. Same link, same robot, same judge, same summary keys,
so a sweep shows wall time and bytes against one-way delay for both modes side by side. The
robot's working time is the sum of the steps' on-board times (``step_done`` says when each
started); the rest of the operator's wait is what the link and the operator add."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ground.console import Console
from scenarios.judge import TruthWatch, bag_held, judge
from scenarios.mission import (
    ClockStall,
    added_time,
    after_abort,
    mission_figures,
    wait_limits,
)
from scenarios.operator_model import ScriptedOperator, draw_response_time
from scenarios.scenario_file import OperatorModel
from shared.operator_vocabulary import Action

__all__ = ["MAX_RETRIES", "STEP_GROUPS", "teleoperate"]

# An action and the check that tells the operator whether it worked are retried together.
STEP_GROUPS: tuple[tuple[str, ...], ...] = (
    ("move_to_rack",), ("look",), ("approach",), ("press_buckle", "verify_release"), ("grasp_handle", "verify_grasp"),
    ("pull_bag", "verify_bag_moved"), ("lift_bag", "finish_lift"), ("carry_clear",),
)
MAX_RETRIES = 2
_POLL_WALL_S = 0.05


class _Stop(Exception):
    """The trial cannot go on (limit reached, a process died, a command refused)."""


def teleoperate(stack: Any, console: Console, model: OperatorModel, *, time_limit: float, seed: int,
                say: Callable[[str], None] = print, wall_limit_s: float | None = None,
                on_tick: Callable[[Any, Console], None] | None = None, slot: str | None = None) -> dict[str, Any]:
    """remove-ctb step by step from the ground, each step in ``slot`` (the mission's ``slot``
    param: the bay the bag is in; None: the steps' default)."""
    clock = stack.clock
    watch = TruthWatch(stack.run_dir / "truth.json")
    helper = ScriptedOperator(console, model, clock, truth=watch.poll, seed=seed, say=say)
    rng = np.random.default_rng([seed, 0x7E1E0])
    mission_wait, wall_wait = wait_limits(stack, time_limit, wall_limit_s)
    t0 = clock.now()
    wall_end = time.monotonic() + wall_wait
    steps: list[dict[str, Any]] = []
    stall = ClockStall(clock)

    def wait_for(what: str, found: Callable[[], Any]) -> Any:
        while True:
            watch.poll()
            helper.poll()  # a step can still ask for help (e.g. no template): the same operator answers
            value = found()
            if value is not None:
                return value
            if clock.now() - t0 > mission_wait:
                raise _Stop(f"time limit: still waiting for {what} {mission_wait:.0f} mission s after the start")
            if time.monotonic() > wall_end:
                raise _Stop(f"no {what} after {wall_wait:.0f} s of wall time")
            dead = [f"{n} exited with code {p.returncode}" for n, p in stack.procs.items() if p.poll() is not None]
            if dead:
                raise _Stop("; ".join(dead))
            stuck = stall.poll()
            if stuck:
                raise _Stop(stuck)
            if on_tick is not None:
                on_tick(stack, console)
            time.sleep(_POLL_WALL_S)

    def run_step(name: str) -> dict[str, Any]:
        after = console.conn.execute("SELECT COALESCE(MAX(id), 0) FROM downlink").fetchone()[0]
        issued = clock.now()
        cid = console.send("step", {"name": name, **({"slot": slot} if slot else {})})
        def answered() -> Any:
            answer = console.command(cid)
            return answer if answer.final else None

        status = wait_for(f"the answer to step {name}", answered)
        if status.status != "accepted":
            raise _Stop(f"step {name} {status.status}: {status.code} {status.detail or ''}".strip())
        def step_done() -> dict[str, Any] | None:
            row = _event_after(console, after, "step_done", name)
            stop = None if row is not None else after_abort(helper, clock, 2 * stack.link.rtt_s + 30.0)
            if stop:
                raise _Stop(f"step {name}: {stop}")
            return row

        done = wait_for(f"step_done of {name}", step_done)
        if helper.decisions and helper.decisions[-1]["action"] == Action.ABORT:
            raise _Stop(f"the operator aborted during {name}: {helper.decisions[-1]['why']}")
        # the snapshot travels on the bulk stream: it may come down before the step_done
        snap = wait_for(f"the snapshot after {name}",
                        lambda: _event_after(console, after, "snapshot", since=done["body"]["t"]))
        data = done["body"]["data"]
        started = data.get("started")  # on board: the robot's own time for the step, no link in it
        robot = done["body"]["t"] - started if started is not None else None
        record = {"step": name, "command_id": cid, "outcome": data.get("outcome"), "reason": data.get("reason"),
                  "issued_at": issued, "done_at": done["received_at"], "robot_time_s": robot,
                  "snapshot_bytes": snap["size"]}
        steps.append(record)
        say(f"step {name}: {record['outcome']}" + (f" ({record['reason']})" if record["reason"] else "")
            + f", {record['done_at'] - issued:.1f} s")
        think = draw_response_time(model.response_time_s, rng)  # the operator looks at the snapshot
        until = clock.now() + think
        wait_for("the operator", lambda: True if clock.now() >= until else None)
        return record

    stopped: str | None = None
    try:
        for group in STEP_GROUPS:
            for attempt in range(MAX_RETRIES + 1):
                results = []
                for name in group:
                    results.append(run_step(name))
                    if results[-1]["outcome"] != "succeeded":
                        break
                if all(r["outcome"] == "succeeded" for r in results) and len(results) == len(group):
                    break
                if attempt == MAX_RETRIES:
                    raise _Stop(f"{'/'.join(group)} failed {MAX_RETRIES + 1} times: {results[-1]['reason'] or results[-1]['outcome']}")
    except _Stop as exc:
        stopped = str(exc)
    truth = watch.poll()
    figures = mission_figures(console, t0, None)
    if steps:
        figures["sim_time_s"] = steps[-1]["done_at"] - t0
    robot_times = [st["robot_time_s"] for st in steps]
    robot = sum(robot_times) if steps and None not in robot_times else None
    figures.update(added_time(figures["sim_time_s"], robot, stack.link.rtt_s))
    verdict = judge(truth, help_requests=figures["help_requests"], time_limit_s=time_limit,
                    success_at=watch.success_at, estop_seen=watch.estop_seen)
    reason = verdict.failure_reason
    if reason and stopped:
        reason += f" (teleop: {stopped})"
    figures.update(outcome=verdict.outcome, failure_reason=reason, task_time_s=verdict.task_time_s,
                   runner_stop=stopped, steps=steps, steps_sent=len(steps),
                   operator_interactions=helper.interactions + len(steps), operator_decisions=helper.decisions,
                   truth=truth, truth_at_estop=watch.estop_truth, bag_held=bag_held(truth))
    return figures


def _event_after(console: Console, after: int, name: str, step: str | None = None,
                 since: float | None = None) -> dict[str, Any] | None:
    """The first Event ``name`` (of ``step``) recorded after row ``after`` and made on board at
    ``since`` or later."""
    for row in console.downlink(after=after, kind="Event"):
        body = row["body"]
        if body.get("name") != name or (since is not None and body.get("t", -1.0) < since):
            continue
        if step is None or (body.get("data") or {}).get("step") == step:
            return row
    return None
