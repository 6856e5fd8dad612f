"""Supervisory control of one trial of a task: ONE command, then only the operator's answers.

The runner sends the task's command (``remove-ctb``, ``inspect-rack``) through the ground
Console, lets the scripted operator answer help requests, and waits for the flight's
FinalReport (or the time limit in mission seconds, or a process that died); the judge then
decides on the world's truth."""

from __future__ import annotations

import json
import math
import sqlite3
import time
from collections.abc import Callable
from typing import Any

from ground.console import Console
from flight.robot.sim.world_spec import SLOTS
from shared.rack_map import RACK_ONE
from scenarios.mission_params import draw_params, target_slot
from scenarios.judge import TruthWatch, Verdict, bag_held, judge, judge_inspection, stow_conditions
from scenarios.operator_model import ScriptedOperator
from scenarios.scenario_file import OperatorModel
from shared.operator_vocabulary import Action

__all__ = ["SETUP", "ClockStall", "added_time", "after_abort", "ground_counts", "mission_figures", "supervise",
           "time_split", "wait_limits"]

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


# a task whose robot must first hold a bag: the command run before it to get there (judged apart)
# and the params it is given (the stow holds the bag in one hand: one over one arm's payload is
# left in its bay, not carried out in both)
SETUP: dict[str, tuple[str, dict[str, Any]]] = {"stow-ctb": ("remove-ctb", {"two_hands": "failed"})}


class _Trial:
    """One command's wait for its final report, the scripted operator answering on the way."""

    def __init__(self, stack: Any, console: Console, operator: ScriptedOperator, watch: TruthWatch,
                 on_tick: Callable[[Any, Console], None] | None) -> None:
        self.stack, self.console, self.operator, self.watch, self.on_tick = stack, console, operator, watch, on_tick

    def run(self, mission: str, args: dict[str, Any], mission_wait: float, wall_wait: float,
            say: Callable[[str], None], after_row: int = 0) -> tuple[str, float, dict[str, Any] | None, str | None]:
        """(command id, mission time sent, its final report row or None, why the wait stopped)."""
        stack, console, clock = self.stack, self.console, self.stack.clock
        t0 = clock.now()
        cid = console.send(mission, args)
        say(f"sent {cid} {mission}{''.join(f' {k}={v}' for k, v in args.items())} at t={t0:.2f}")
        wall_end = time.monotonic() + wall_wait
        grace = 2 * stack.link.rtt_s + 30.0
        stall = ClockStall(clock, started=stack.started)
        while True:
            self.watch.poll()
            self.operator.poll()
            status = console.command(cid)
            if status.status in ("rejected", "expired"):
                return cid, t0, None, f"{mission} {status.status}: {status.code} {status.detail or ''}".strip()
            finals = console.downlink(after=after_row, kind="FinalReport")
            if finals:
                return cid, t0, finals[-1], None
            if clock.now() - t0 > mission_wait:
                return cid, t0, None, f"no final report {mission_wait:.0f} mission s after the command"
            if time.monotonic() > wall_end:
                return cid, t0, None, f"no final report after {wall_wait:.0f} s of wall time"
            dead = [f"{n} exited with code {p.returncode}" for n, p in stack.procs.items() if p.poll() is not None]
            if dead:
                return cid, t0, None, "; ".join(dead)
            stopped = after_abort(self.operator, clock, grace) or stall.poll()
            if stopped:
                return cid, t0, None, stopped
            if self.on_tick is not None:
                self.on_tick(stack, console)
            time.sleep(_POLL_WALL_S)


def supervise(stack: Any, console: Console, model: OperatorModel, *, time_limit: float, seed: int,
              say: Callable[[str], None] = print, wall_limit_s: float | None = None,
              on_tick: Callable[[Any, Console], None] | None = None,
              params: dict[str, Any] | None = None, mission: str = "remove-ctb") -> dict[str, Any]:
    """One trial: the task's one command (after its setup command, if it has one: stow-ctb first
    runs remove-ctb so the robot holds a bag, from the world's bag slot; the setup is reported apart
    and not judged), the operator's answers, the judge's verdict. ``params``: the command's
    arguments, already drawn (:func:`scenarios.mission_params.draw_params`)."""
    clock = stack.clock
    args = dict(params or {})
    target = target_slot(mission, args)
    watch = TruthWatch(stack.run_dir / "truth.json",
                       conditions=(lambda truth: stow_conditions(truth, target)) if target else None)
    operator = ScriptedOperator(console, model, clock, truth=watch.poll, seed=seed, say=say)
    mission_wait, wall_wait = wait_limits(stack, time_limit, wall_limit_s)
    trial = _Trial(stack, console, operator, watch, on_tick)
    setup: dict[str, Any] | None = None
    after_row = 0
    if mission in SETUP:
        name, given = SETUP[mission]
        setup_args = draw_params(given, name, stack.world, seed)  # and its task file's: the bag's slot
        scid, st0, sfinal, sstopped = trial.run(name, setup_args, mission_wait, wall_wait, say)
        setup = {"mission": name, "args": setup_args, "command_id": scid, "stopped": sstopped,
                 "outcome": (sfinal or {}).get("body", {}).get("outcome"),
                 "help_requests": ground_counts(console.conn)["help_requests"]}
        if sfinal is not None:
            setup["sim_time_s"] = sfinal["received_at"] - st0
            setup["ended_at"] = sfinal["received_at"]  # mission time: the link's bytes until then are the setup's
            after_row = sfinal["id"]
        if setup["outcome"] != "succeeded":
            figures = mission_figures(console, st0, None)
            figures.update(outcome="failed", failure_reason=f"the setup ({name}) did not succeed: "
                           f"{setup['outcome'] or sstopped}", task_time_s=None, runner_stop=sstopped, setup=setup,
                           operator_interactions=operator.interactions, operator_decisions=operator.decisions,
                           command_id=scid, truth=watch.poll(), truth_at_estop=watch.estop_truth,
                           bag_held=bag_held(watch.last))
            figures.update(time_split(None, None, None))
            figures.update(added_time(figures["sim_time_s"], None, stack.link.rtt_s))
            return figures
        watch.success_at = None  # the stow's success is what counts from here
    cid, t0, final, stopped = trial.run(mission, args, mission_wait, wall_wait, say, after_row)
    truth = watch.poll()
    figures = mission_figures(console, t0, final, after_row)
    started = (truth or {}).get("mission_started")
    if setup is not None:  # the stow's own start on board, not the setup's
        started = ((final or {}).get("body", {}).get("figures") or {}).get("started", started)
    verdict: Verdict
    if mission == "inspect-rack":
        rack_one = [s for s, v in SLOTS.items() if v.rack == RACK_ONE]  # the rack inspect-rack looks into
        verdict = judge_inspection(truth, figures["final_report"], rack_one, help_requests=figures["help_requests"],
                                   time_limit_s=time_limit)
    else:
        verdict = judge(truth, help_requests=figures["help_requests"], time_limit_s=time_limit,
                        success_at=watch.success_at, estop_seen=watch.estop_seen, conditions=watch.conditions,
                        started=started)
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
    if setup is not None:
        figures["setup"] = setup
    if target is not None:
        figures["target_slot"] = target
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


def mission_figures(console: Console, t0: float, final: dict[str, Any] | None, after_row: int = 0) -> dict[str, Any]:
    """What the ground's records say about the trial (``after_row``: the downlink row of a setup
    command's final report; its help requests are the setup's, not the task's)."""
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
    out["help_asked"] = help_asked(conn, after_row)
    out["help_requests"] = len(out["help_asked"])
    if final is not None:
        body = final["body"]
        figures = body.get("figures") or {}
        out["final_report"] = {"outcome": body.get("outcome"), "t": body.get("t"), "figures": figures,
                               "received_at": final["received_at"]}
        out["final_delay_s"] = final["received_at"] - body["t"]
        out["recoveries"] = int(figures.get("recoveries_tactile", 0) or 0)
    return out


def help_asked(conn: sqlite3.Connection, after_row: int = 0) -> list[dict[str, Any]]:
    """Every help request the ground received after downlink row ``after_row``, answered or not:
    its element, reason and on-board time."""
    rows = conn.execute("SELECT body FROM downlink WHERE type='HelpRequest' AND id > ? ORDER BY id", (after_row,))
    asked = []
    for (body,) in rows:
        request = json.loads(body)
        asked.append({"id": request.get("id"), "element": request.get("element"), "reason": request.get("reason"),
                      "t": request.get("t")})
    return asked


def ground_counts(conn: sqlite3.Connection) -> dict[str, int]:
    """Operator commands sent, help requests and e-stops received, from the station's records."""
    def count(sql: str) -> int:
        return conn.execute(sql).fetchone()[0]

    event = "SELECT COUNT(*) FROM downlink WHERE type='Event' AND json_extract(body, '$.name')="
    return {"operator_commands": count("SELECT COUNT(*) FROM commands"),
            "help_requests": count("SELECT COUNT(*) FROM downlink WHERE type='HelpRequest'"),
            "estops": count(event + "'estop'"), "estops_cleared": count(event + "'estop_cleared'")}
