"""The remove-ctb mission in one process (sim host, autonomy, TaskForce engine) on a
ManualClock, judged by the world oracle: strap released, bag >= 0.3 m out and clear of the
rack (held in the hand, not dropped), no e-stop standing, the engine's outcome ``succeeded``.
The tests of the press end once the press's step succeeded (strap released, no e-stop)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.downlink import REPORT_PERIOD_S
from flight.dispatcher import Rejected
from flight.robot.sim.model import HAND_JOINTS
from flight.simhost import SimHost
from flight.taskforce import PendingHelp
from scenarios.offline_link import offline_endpoint
from shared.clock import ManualClock
from shared.protocol import TIME_UNIT_S, Command, OperatorAction, StateReport, decode
from shared.states import ElementState as S

NOMINAL_LIMIT_S = 180.0  # issue 7: nominal within 180 s of simulated time
MAX_SIM_S = 300.0  # a run still going after this has hung
# the restraint marker 2 cm low: the middle of the paper scenario's 1-3 cm range, beyond what the
# harder presses at the estimate reach, found on the search's second ring
DISPLACED = [{"name": "marker_displaced", "params": {"object": "restraint", "offset_m": [0, 0, -0.020]}}]
# the restraint marker 3 cm low: behind the button's housing, never seen from the look posture
HIDDEN = [{"name": "marker_displaced", "params": {"object": "restraint", "offset_m": [0, 0, -0.030]}}]
# the bag's markers 5 mm off in x/y/z and turned 2 deg: its estimate is off by as much
CTB_OFF = [{"name": "marker_displaced",
            "params": {"object": "ctb", "offset_m": [0.005, -0.005, -0.005], "rot_deg": [0, 0, 2]}}]


@dataclass
class MissionRun:
    outcome: str | None
    sim_s: float
    truth: dict[str, Any]
    bag_z_after_hold: float
    counters: dict[str, int]
    help_requests: int
    recovered: list[str]  # elements whose recovery (tactile search) ended done
    failures: list[str]  # the payload of every element's "failed" event, as text
    estop_holds: list[float]  # per e-stop: how far an arm, waist, neck or carriage joint (rad, m) or the bag moved while it waited
    reports: list[tuple[float, StateReport]]  # the StateReports sent down, with when (s since the tree's epoch)
    compute_s: float  # the robot's computing, as the flight measured it
    waiting_s: float  # the block's waits for the operator
    busy_ticks: int  # flight loop turns in which the robot worked


RESET_AFTER_S = 5.0  # the operator's reset comes this long after an e-stop
FINGERS = {n for side in HAND_JOINTS.values() for n in side}  # compliant: they settle on what they touch


def _body_joints(host: SimHost) -> np.ndarray:
    state = host.robot.joint_state()
    return np.array([q for n, q in zip(state.names, state.position) if n not in FINGERS])


Answer = Callable[[Autonomy, SimHost, PendingHelp], OperatorAction]


def run_mission(run_dir: Path, seed: int, faults: list[dict[str, Any]], answer: Answer | None = None,
                until: str | None = None) -> MissionRun:
    """The mission to its end (or until its step ``until`` succeeded: the tests of the press need
    not carry the bag); an e-stop is reset by the operator RESET_AFTER_S later, another help
    request is answered by ``answer`` (if given) RESET_AFTER_S later."""
    clock = ManualClock()
    app = FlightApp(offline_endpoint(run_dir, clock), clock, {})
    host = SimHost(run_dir, clock, seed=seed, faults=faults)
    auto = Autonomy(app, host.robot, clock, run_dir, "test", planner_wrapper=host.planner,
                    on_mission_start=host.on_mission_start)
    reports: list[tuple[float, StateReport]] = []
    send = app.endpoint.send

    def record(payload: bytes, **kw: Any) -> Any:
        message = decode(payload)
        if isinstance(message, StateReport):
            reports.append((clock.now() - auto.engine.epoch, message))  # type: ignore[union-attr]
        return send(payload, **kw)

    app.endpoint.send = record  # type: ignore[method-assign]
    try:
        mission = Command("remove-ctb", {})
        app.dispatcher.resolve(mission)(mission, app)
        assert auto.engine is not None
        recovered: list[str] = []
        failures: list[str] = []
        auto.engine.on_event(lambda ev: recovered.append(ev.source)
                             if ev.source.endswith(".recover") and ev.name == "done" else None)
        auto.engine.on_event(lambda ev: failures.append(str(ev.payload)) if ev.name == "failed" else None)
        holds: list[float] = []
        busy = 0
        [stop] = [el for el in auto.engine.root.walk() if el.path == f"remove_ctb.{until}"] if until else [None]
        while not auto.engine.finished and clock.now() < MAX_SIM_S:
            if stop is not None and stop.state is S.SUCCEEDED:
                break
            if auto.tick():
                busy += 1
            else:
                if auto.estop.pending is None:
                    if answer is None or not auto.engine.pending_help():
                        break  # idle: a help request waits for the operator
                    clock.advance(RESET_AFTER_S)
                    auto.actions.answer(answer(auto, host, auto.engine.pending_help()[0]), app)
                    continue
                before = (_body_joints(host), host.oracle.object_pose("ctb").position.copy())
                clock.advance(RESET_AFTER_S)
                host.robot.advance(0.5)  # the world goes on while the robot holds
                bag = host.oracle.object_pose("ctb").position
                holds.append(float(max(np.max(np.abs(_body_joints(host) - before[0])), np.max(np.abs(bag - before[1])))))
                auto.actions.answer(OperatorAction("reset", request=auto.estop.pending), app)
                continue
            host.tick()
        sim_s = clock.now()
        truth = host.truth()
        host.robot.advance(3.0)  # still held 3 s later: carried, not balanced on a falling path
        return MissionRun(auto.engine.outcome, sim_s, truth, host.oracle.object_pose("ctb").position[2],
                          dict(auto.services.counters), auto.downlink.help_count, recovered, failures, holds, reports,
                          auto.compute.total_s, auto.time.waiting_s, busy)
    finally:
        auto.close()
        host.close()


def _assert_success(run: MissionRun) -> None:
    t = run.truth
    assert run.outcome == "succeeded", (run.outcome, run.help_requests, t)
    assert t["strap_released"], t
    assert t["bag_out_m"] >= 0.3, t
    assert t["bag_clear"], t
    assert not t["estop"], t
    assert run.bag_z_after_hold > 0.9, run.bag_z_after_hold  # in the hand, not on the floor (~0.2 m)
    assert t["bag_held"] and not t["bag_dropped"], t


def _assert_pressed(run: MissionRun) -> None:
    t = run.truth
    assert run.outcome is None, (run.outcome, run.failures)  # still going: the press's step succeeded
    assert t["strap_released"] and not t["estop"], t
    assert t["bag_out_m"] < 0.01, t  # nothing else done yet


@pytest.mark.slow
def test_displaced_marker_is_saved_by_the_tactile_search(tmp_path: Path) -> None:
    # the press misses, the check fails, the step is redone once, then the tactile search finds
    # the button; no help needed
    run = run_mission(tmp_path, seed=1, faults=DISPLACED, until="press_buckle")
    _assert_pressed(run)
    assert run.recovered == ["remove_ctb.press_buckle.recover"], run.recovered
    assert run.counters.get("recoveries_tactile") == 1, run.counters
    assert run.help_requests == 0


@pytest.mark.slow
def test_a_hidden_marker_is_placed_by_the_operator_who_also_judges_the_press(tmp_path: Path) -> None:
    asked: list[PendingHelp] = []

    def place(auto: Autonomy, host: SimHost, req: PendingHelp) -> OperatorAction:
        asked.append(req)
        if "place" not in req.responses:  # the press's check cannot see the strap: the person can
            ref = np.asarray(req.context["estimates"]["restraint"]["position"])
            moved = np.linalg.norm(np.asarray(host.truth()["objects"]["restraint"]["position"]) - ref)
            return OperatorAction("skip" if moved >= 0.05 else "retry", request=req.id)
        scene = auto.services.scene
        # a correction the request does not accept is refused whole: the bag's template keeps no offset
        with pytest.raises(Rejected, match="accepts"):
            auto.actions.answer(OperatorAction("adjust", request=req.id, params={"object": "ctb", "dz": 0.01}), auto.app)
        assert float(np.linalg.norm(scene.offset("ctb").translation)) == 0.0
        with pytest.raises(Rejected, match="from perception"):  # the bag has perception's template
            bag = {"object": "ctb", "position": [2.0, 0.0, 1.2]}
            auto.actions.answer(OperatorAction("place", request=req.id, params=bag), auto.app)
        for params, words in (({"object": "drill", "position": [2.0, 0, 1.2]}, "one of .*ctb, .*restraint"),
                              ({"object": "restraint", "position": "2,0,1.2"}, "params.position"),
                              ({"object": "restraint", "position": [2000.0, 0, 1200.0]}, "beyond the 3 m")):
            with pytest.raises(Rejected, match=words):
                auto.actions.answer(OperatorAction("place", request=req.id, params=params), auto.app)
        assert "restraint" not in scene and req.id in auto.engine.help  # still asking
        true = host.truth()["objects"]["restraint"]
        w, x, y, z = true["quaternion"]
        position = np.asarray(true["position"]) + [0.003, -0.002, 0.003]  # a person's few mm
        return OperatorAction("place", request=req.id, params={
            "object": "restraint", "position": position.tolist(),
            "rpy_deg": Rotation.from_quat([x, y, z, w]).as_euler("xyz", degrees=True).round().tolist()})

    run = run_mission(tmp_path, seed=1, faults=HIDDEN, answer=place, until="press_buckle")
    _assert_pressed(run)
    reasons = [r.reason for r in asked]
    assert reasons[0] == "no template for restraint after 20 s" and asked[0].responses[0] == "place", reasons
    assert "ctb" in asked[0].context["estimates"]
    # then the press's check, which cannot see the strap, asks whether it moved (once per press);
    # the released strap may swing its low marker into the cameras' view, and then the check
    # sees it move and asks nothing (when is the robot's computing time: it varies with the load)
    assert set(reasons[1:]) <= {"restraint not seen by perception (its template is the operator's): did it move?"}, reasons
    assert run.help_requests == len(asked) <= 3
    # each answer came RESET_AFTER_S after its request: the block waited, it did not work
    assert run.waiting_s == pytest.approx(RESET_AFTER_S * len(asked), abs=0.2), run.waiting_s


@pytest.mark.slow
def test_bag_estimate_off_5mm_and_2deg_and_two_dropped_motions_still_hooks_and_carries(tmp_path: Path) -> None:
    # once a hard squeeze on the bag's top with this error: the bag rolled over in the pull. The
    # controller also drops the first two trajectories part-way (a drive faulting out): the
    # execute watcher plans again from where the robot stopped, with no help
    drops = [{"name": "exec_failures", "params": {"count": 2}}]
    run = run_mission(tmp_path, seed=2, faults=CTB_OFF + drops)
    _assert_success(run)
    assert run.help_requests == 0
    assert sum("drive_fault" in f for f in run.failures) == 2, run.failures
    assert run.sim_s <= NOMINAL_LIMIT_S, run.sim_s
    # the robot's thinking is mission time: every working turn let tick_dt pass, and its
    # computing on top (planning, IK, perception: a few seconds of CPU); nothing waited
    assert run.compute_s > 0.5 and run.waiting_s == 0.0, (run.compute_s, run.waiting_s)
    assert run.sim_s == pytest.approx(run.busy_ticks * 0.05 + run.compute_s, abs=0.1), (run.sim_s, run.busy_ticks)
    # state changes wait REPORT_PERIOD_S after the first of their batch (only the last batch, sent
    # with the final report, goes early), so a step's end and the next one's start share a bundle
    *batches, _ = run.reports
    changes = sum(len(r.changes) for _, r in run.reports)
    assert batches and 3 * len(run.reports) <= changes, [(round(t, 1), len(r.changes)) for t, r in run.reports]
    for sent, report in batches:
        oldest = min(c.dt for c in report.changes) * TIME_UNIT_S
        assert sent - oldest >= REPORT_PERIOD_S - 0.2, (sent, oldest)


@pytest.mark.slow
def test_an_estop_mid_press_holds_still_asks_once_and_goes_on_after_the_reset(tmp_path: Path) -> None:
    # 34 s into the task the arm is pressing the buckle's button (the press line runs from ~32 to
    # ~36 s): the strap may let go while it is stopped; after the reset the cut motion is planned
    # again and the check compares with the restraint as it was before the press, so a strap
    # already released counts as released
    run = run_mission(tmp_path, seed=3, faults=[{"name": "estop_fault", "params": {"at_s": 34.0}}],
                      until="press_buckle")
    _assert_pressed(run)
    assert run.help_requests == 1  # the e-stop's, answered with the reset
    assert len(run.estop_holds) == 1 and run.estop_holds[0] < 0.005, run.estop_holds
