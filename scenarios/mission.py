"""Supervisory control of one trial of a task: ONE command, then only the operator's answers.

The runner sends the task's command (``remove-ctb``, ``inspect-rack``) through the ground
Console, lets the scripted operator answer help requests, and waits for the flight's
FinalReport (or the time limit in mission seconds, or a process that died); the judge then
decides on the world's truth."""

from __future__ import annotations

import math
import sqlite3
import time
from collections.abc import Callable
from typing import Any

from ground.console import Console
from flight.robot.sim.world_spec import SLOTS
from scenarios.judge import TruthWatch, Verdict, bag_held, judge, judge_inspection
from scenarios.operator_model import ScriptedOperator
from scenarios.scenario_file import OperatorModel
from shared.operator_vocabulary import Action

__all__ = ["ClockStall", "added_time", "after_abort", "ground_counts", "mission_figures", "supervise", "time_split",
           "wait_limits"]

_POLL_WALL_S = 0.05
STALL_WALL_S = 60.0  # the mission clock standing still this long (wall) means the flight is stuck
# ...or this long after the flight was (re)started: a restarted flight holds the clock until it
# has imported, restored the world and its block (tens of seconds on a loaded machine)
RESTART_WALL_S = 180.0


class ClockStall:
    """Whether the mission clock has stood still for ``wall_s`` of wall time (the flight, its
    master, froze it for physics and stopped): the mission-time limit would then never come. A
    flight started since the clock last moved (a crash's restart) has ``restart_wall_s``."""

    def __init__(self, clock: Any, wall_s: float = STALL_WALL_S, *, started: dict[str, float] | None = None,
                 restart_wall_s: float = RESTART_WALL_S) -> None:
        self.clock, self.wall_s, self.restart_wall_s = clock, wall_s, restart_wall_s
        self.started = started if started is not None else {}
        self._t, self._since = clock.now(), time.monotonic()

    def poll(self) -> str | None:
        now = self.clock.now()
        if now != self._t:
            self._t, self._since = now, time.monotonic()
            return None
        stood = time.monotonic() - self._since
        restarted = self.started.get("flight", -math.inf) > self._since
        limit = self.restart_wall_s if restarted else self.wall_s
        return f"the mission clock stood still at t={now:.1f} for {stood:.0f} s of wall time" if stood > limit else None


# round trips the runner waits beyond the task's time limit: the command goes up and the result
# comes down (one), and a copy lost on the way, with nothing else on the link, looks like an
# outage: a probe's round trip, then the copy's (about two more; at 22.3 min, 3 hours in all)
WAIT_ROUND_TRIPS = 4


def wait_limits(stack: Any, time_limit: float, wall_limit_s: float | None) -> tuple[float, float]:
    """(mission seconds after the command's issue, wall seconds) the runner waits at most: the
    task's time limit plus WAIT_ROUND_TRIPS round trips (the judge, not this wait, decides
    whether the task was done in time)."""
    mission = time_limit + WAIT_ROUND_TRIPS * stack.link.rtt_s + max(30.0, 0.1 * time_limit)
    wall = wall_limit_s if wall_limit_s is not None else 4 * time_limit + 2 * stack.link.rtt_s / stack.rate + 180.0
    return mission, wall


def supervise(stack: Any, console: Console, model: OperatorModel, *, time_limit: float, seed: int,
              say: Callable[[str], None] = print, wall_limit_s: float | None = None,
              on_tick: Callable[[Any, Console], None] | None = None,
              params: dict[str, Any] | None = None, mission: str = "remove-ctb") -> dict[str, Any]:
    clock = stack.clock
    watch = TruthWatch(stack.run_dir / "truth.json")
    operator = ScriptedOperator(console, model, clock, truth=watch.poll, seed=seed, say=say)
    mission_wait, wall_wait = wait_limits(stack, time_limit, wall_limit_s)
    t0 = clock.now()
    # remove-ctb: the operator names the slot the bag is in (the manifest says so); the robot
    # finds it there. inspect-rack looks into every slot: it is told none
    slot = ((stack.world or {}).get("bag") or {}).get("slot") if mission == "remove-ctb" else None
    args = {**({"slot": slot} if slot else {}), **(params or {})}
    cid = console.send(mission, args)
    say(f"sent {cid} {mission}{''.join(f' {k}={v}' for k, v in args.items())} at t={t0:.2f}")
    wall_end = time.monotonic() + wall_wait
    stopped: str | None = None
    final = None
    grace = 2 * stack.link.rtt_s + 30.0
    stall = ClockStall(clock, started=stack.started)
    while True:
        watch.poll()
        operator.poll()
        status = console.command(cid)
        if status.status in ("rejected", "expired"):
            stopped = f"{mission} {status.status}: {status.code} {status.detail or ''}".strip()
            break
        final = console.final_report()
        if final is not None:
            break
        if clock.now() - t0 > mission_wait:
            stopped = f"no final report {mission_wait:.0f} mission s after the command"
            break
        if time.monotonic() > wall_end:
            stopped = f"no final report after {wall_wait:.0f} s of wall time"
            break
        dead = [f"{n} exited with code {p.returncode}" for n, p in stack.procs.items() if p.poll() is not None]
        if dead:
            stopped = "; ".join(dead)
            break
        stopped = after_abort(operator, clock, grace) or stall.poll()
        if stopped:
            break
        if on_tick is not None:
            on_tick(stack, console)
        time.sleep(_POLL_WALL_S)
    truth = watch.poll()
    figures = mission_figures(console, t0, final)
    verdict: Verdict
    if mission == "inspect-rack":
        verdict = judge_inspection(truth, figures["final_report"], list(SLOTS), help_requests=figures["help_requests"],
                                   time_limit_s=time_limit)
    else:
        verdict = judge(truth, help_requests=figures["help_requests"], time_limit_s=time_limit,
                        success_at=watch.success_at, estop_seen=watch.estop_seen)
    reason = verdict.failure_reason
    flight_reason = (final or {}).get("body", {}).get("figures", {}).get("reason")
    if reason and flight_reason:
        reason += f" (flight: {flight_reason})"
    if reason and stopped:
        reason += f" (runner: {stopped})"
    figures.update(
        outcome=verdict.outcome, failure_reason=reason, task_time_s=verdict.task_time_s, runner_stop=stopped,
        operator_interactions=operator.interactions, operator_decisions=operator.decisions, command_id=cid,
        truth=truth, truth_at_estop=watch.estop_truth, bag_held=bag_held(truth),
    )
    started = (truth or {}).get("mission_started")
    if figures.get("task_time_s") is None and started is not None and final:
        figures["task_time_s"] = final["body"]["t"] - started
    figures.update(time_split(final, started, figures["task_time_s"]))
    figures.update(added_time(figures["sim_time_s"], figures["robot_time_s"], stack.link.rtt_s))
    return figures


def time_split(final: dict[str, Any] | None, started: float | None, task_time_s: float | None) -> dict[str, Any]:
    """The robot's own working time on board (start to final report, less its waits for the
    operator: a paused block, a pending help request or e-stop), split into computing (its
    planning, IK and perception, as the flight measured them) and moving (the rest: motions,
    settling, looking)."""
    body = (final or {}).get("body") or {}
    flight = body.get("figures") or {}
    compute = _figure(flight.get("compute_s"))
    waiting = _figure(flight.get("waiting_s")) or 0.0
    on_board = body["t"] - started if final and started is not None else task_time_s
    robot = max(0.0, on_board - waiting) if on_board is not None else None
    moving = max(0.0, robot - compute) if robot is not None and compute is not None else None
    return {"robot_time_s": robot, "compute_s": compute, "moving_s": moving, "waiting_on_board_s": waiting}


def _figure(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def added_time(sim_time_s: float | None, robot_time_s: float | None, rtt_s: float) -> dict[str, Any]:
    """What the link and the operator add to the robot's own working time (on board), in
    mission seconds and in round trips: the figure that tells supervisory control (about one
    round trip) from teleoperation (about one per step) at any delay."""
    added = sim_time_s - robot_time_s if sim_time_s is not None and robot_time_s is not None else None
    trips = added / rtt_s if added is not None and rtt_s > 0 else None
    return {"robot_time_s": robot_time_s, "added_time_s": added, "added_round_trips": trips}


def after_abort(operator: ScriptedOperator, clock: Any, grace: float) -> str | None:
    """Why to stop waiting, when the operator aborted ``grace`` mission seconds ago and no final
    report came (the flight must say how the mission ended; the runner will not wait forever)."""
    last = operator.decisions[-1] if operator.decisions else None
    if last is None or last["action"] != Action.ABORT or clock.now() - last["t"] < grace:
        return None
    return f"the operator aborted at t={last['t']:.1f} and no final report came down within {grace:.0f} s"


def mission_figures(console: Console, t0: float, final: dict[str, Any] | None) -> dict[str, Any]:
    """What the ground's records say about the trial."""
    conn = console.conn
    by_name = dict(conn.execute("SELECT name, COUNT(*) FROM commands GROUP BY name").fetchall())
    rejected = [dict(zip(("id", "name", "code", "detail"), r)) for r in conn.execute(
        "SELECT id, name, code, detail FROM commands WHERE status IN ('rejected', 'expired')")]
    now = console.clock.now()
    out: dict[str, Any] = {
        **ground_counts(conn), "commands_by_name": by_name,
        "commands_refused": rejected, "sim_time_s": (final["received_at"] if final else now) - t0,
        "final_report": None, "final_delay_s": None, "recoveries": 0,
    }
    if final is not None:
        body = final["body"]
        figures = body.get("figures") or {}
        out["final_report"] = {"outcome": body.get("outcome"), "t": body.get("t"), "figures": figures,
                               "received_at": final["received_at"]}
        out["final_delay_s"] = final["received_at"] - body["t"]
        out["recoveries"] = int(figures.get("recoveries_tactile", 0) or 0)
    return out


def ground_counts(conn: sqlite3.Connection) -> dict[str, int]:
    """Operator commands sent, help requests and e-stops received, from the station's records."""
    def count(sql: str) -> int:
        return conn.execute(sql).fetchone()[0]

    event = "SELECT COUNT(*) FROM downlink WHERE type='Event' AND json_extract(body, '$.name')="
    return {"operator_commands": count("SELECT COUNT(*) FROM commands"),
            "help_requests": count("SELECT COUNT(*) FROM downlink WHERE type='HelpRequest'"),
            "estops": count(event + "'estop'"), "estops_cleared": count(event + "'estop_cleared'")}
