"""A check that counts an object no longer seen as moved (a released strap swings out of view)
does so only for an object that was seen steadily before its step began: a marker seen now and
then (half covered by the button, at a grazing angle) proves nothing by not being seen."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.control.outcome import Outcome, Reason
from flight.perception.messages import (MARKERS_TOPIC, MarkerDetection, MarkerDetections, ObjectPose, TemplatePlacement,
                                        object_pose_topic)
from flight.planning.motion import Plan
from flight.robot.interface import Pose
from flight.task_library.memory import StepMemory
from flight.task_library.sightings import STEADY_WINDOW_S, Sightings
from flight.taskforce import BlockSpec, Engine, build
from flight.topics import TopicBus
from shared.clock import ManualClock
from tests.flight.test_step_memory import P1, Q, REG

FRAME_S = 0.4  # the cameras' frame period in flight (2.5 Hz)
RESTRAINT = Pose(np.array(P1), np.array(Q))
OTHER = MarkerDetection(7, 0.05, Pose(np.array([2.2, 0.1, 1.2]), np.array(Q)), ("head_left", "head_right"), 0.3)
STRAP = MarkerDetection(3, 0.05, RESTRAINT, ("head_left", "head_right"), 0.3)


def frame(bus: TopicBus, t: float, strap_seen: bool) -> None:
    """One camera frame: the bag's marker always, the strap's when ``strap_seen`` (its filtered
    pose published first, as perception does)."""
    if strap_seen:
        bus.publish(object_pose_topic("restraint"), ObjectPose("restraint", RESTRAINT, t, 5))
    bus.publish(MARKERS_TOPIC, MarkerDetections((OTHER, STRAP) if strap_seen else (OTHER,), t))


def press_and_check(seen_before: int | None) -> tuple[str | None, dict]:
    """The press step's plan, an action, then its vanish-ok check while the strap is never
    seen again; before the block, 15 frames of which ``seen_before`` saw the strap (None: no
    frames on record, as after a restart)."""
    spec = BlockSpec("press_like")
    spec.add("plan", "record_plan", step="press", object="restraint", position=P1)
    spec.add("press", "counter", ticks=20)
    spec.add("check", "verify_moved", object="restraint", step="press", min_move_m=0.05, vanish_ok=True,
             settle_s=0.5, observe_s=2.0)
    spec.chain("plan", "press", "check")
    spec.connect("check.done", "self.succeeded")
    spec.connect("check.failed", "self.failed")
    clock = ManualClock(100.0)
    services = SimpleNamespace(bus=TopicBus(), scene={})  # no template the operator placed
    eng = Engine(build(spec, "press_like", REG), clock, services=services, memory=StepMemory())
    if seen_before is not None:  # 15 frames, all well inside the window before the block begins
        clock.advance(0.1)
        for i in range(15):
            frame(services.bus, clock.now(), strap_seen=i < seen_before)
            clock.advance(FRAME_S if i < 14 else 0.3)
    eng.start()
    events = []
    eng.on_event(events.append)
    next_frame = clock.now()
    for _ in range(400):
        if clock.now() >= next_frame:
            frame(services.bus, clock.now(), strap_seen=False)
            next_frame += FRAME_S
        eng.tick()
        clock.advance(0.05)
        if eng.finished:
            break
    check = [e for e in events if e.source.endswith("check") and e.name in ("done", "failed")]
    assert check, [(e.source, e.name) for e in events]
    return eng.outcome, dict(check[-1].payload)


def test_a_steadily_seen_strap_that_vanishes_counts_as_released() -> None:
    outcome, payload = press_and_check(seen_before=15)
    assert outcome == "succeeded" and payload.get("vanished") is True, payload


def test_a_strap_seen_now_and_then_that_is_not_seen_is_not_taken_for_released() -> None:
    outcome, payload = press_and_check(seen_before=5)
    assert outcome == "failed" and payload["reason"] == "not_moved", payload
    assert "5 of 15 frames" in payload["detail"], payload


def test_with_no_record_of_before_a_vanish_counts_as_it_did() -> None:
    outcome, payload = press_and_check(seen_before=None)
    assert outcome == "succeeded" and payload.get("vanished") is True, payload


@pytest.mark.parametrize("seen, share_ok", [(12, True), (11, False)])
def test_steady_means_four_in_five_frames_of_the_window_before(seen: int, share_ok: bool) -> None:
    bus, t = TopicBus(), 50.0
    sight = Sightings(bus, "restraint")
    for i in range(15):
        frame(bus, t + i * FRAME_S, strap_seen=i < seen)
    began = t + 14 * FRAME_S + 0.3  # every frame well inside the window
    assert sight.seen_before(began) == (seen, 15)
    assert sight.steady_before(began) is share_ok
    assert sight.seen_before(began + 2 * STEADY_WINDOW_S) == (0, 0)  # frames older than the window do not count


class _PlannerLosingTheTemplate:
    """Each probe's plan cannot be made, and while the first is tried perception takes the
    template out (its marker not seen for a while)."""

    def __init__(self, scene: PlanningScene) -> None:
        self.scene, self.calls = scene, 0

    def plan_set(self, obj: str, waypoint_set: str, state: object, **kw: object) -> Plan:
        self.calls += 1
        self.scene.on_remove(obj)
        return Plan(Outcome("plan", Reason.NO_IK, "no pose reaches it", obj, waypoint_set), obj, waypoint_set, "right")


def test_a_search_whose_template_leaves_the_scene_fails_saying_so() -> None:
    spec = BlockSpec("search_like")
    spec.add("plan", "record_plan", step="press", object="restraint", position=P1)
    spec.add("search", "tactile_search", step="press", object="restraint", rings=2, max_probes=8)
    spec.chain("plan", "search")
    spec.connect("search.done", "self.succeeded")
    spec.connect("search.failed", "self.failed")
    clock = ManualClock(10.0)
    scene = PlanningScene(TemplateLibrary())
    scene.on_upsert(TemplatePlacement("restraint", "restraint_buckle", RESTRAINT, clock.now()))
    planner = _PlannerLosingTheTemplate(scene)
    robot = SimpleNamespace(joint_state=lambda: None)
    services = SimpleNamespace(bus=TopicBus(), scene=scene, planner=planner, robot=robot, clock=clock)
    eng = Engine(build(spec, "search_like", REG), clock, services=services, memory=StepMemory())
    events = []
    eng.on_event(events.append)
    eng.start()
    for _ in range(20):
        eng.tick()
        clock.advance(0.05)
        if eng.finished:
            break
    failed = [e.payload for e in events if e.source.endswith("search") and e.name == "failed"]
    assert eng.outcome == "failed" and failed and failed[0].get("reason") == "no_template", failed
    assert planner.calls == 1  # no probe planned on a template that is gone
