"""A stiff buckle: the soft press moves its button short of the release, so the recovery presses
harder (aimed deeper on the soft arm), watched on the wrist: against a buckle beyond what the
template allows it stops at its force limit, the strap still on; a 24 N one it lets go."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import pytest

from flight.robot.interface import Pose
from flight.robot.sim.world_spec import WorldSpec
from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from shared.clock import ManualClock
from tests.flight.task_rig import TaskRig, payload
from tests.planning.flight_world import PlanningWorldFixture

DEEPER = [0.004, 0.008, 0.012, 0.016]  # the mission's, and one more: never reached on a 45 N buckle
FORCE_MAX = 60.0  # the press waypoints' wrench.force_max (restraint_buckle.yaml)
SEARCH = ("search", "tactile_search", {"step": "press", "waypoint_set": "probe_button", "rings": 1,
                                       "max_probes": len(DEEPER) + 1, "deeper_m": DEEPER})  # and one ring probe


def test_harder_presses_stop_at_the_force_limit_and_release_a_stiff_buckle() -> None:
    spec = WorldSpec()
    world = PlanningWorldFixture(spec=replace(spec, restraint=replace(spec.restraint, buckle_force_n=45.0)))
    world.go_to_station()
    world.place_from_truth("ctb", "restraint")
    rig = TaskRig(world)
    # 45 N: beyond the template (its button needs more than 60 N at the wrist); the plan gives
    # the search its centre
    outcome, events = rig.run(
        ("plan", "plan_step", {"step": "press", "object": "restraint", "waypoint_set": "press_button"}), SEARCH)
    failed = payload(events, "search", "failed")
    assert outcome == "failed" and failed["reason"] == "search_exhausted", failed
    tried = failed["tried_probes"]
    harder = [p for p in tried if p["lateral_m"] == p["vertical_m"] == 0.0]
    assert harder and all(p["deeper_m"] > 0 for p in harder), tried
    # the first press stopped for its force ends the escalation: no deeper one after it
    stopped = [i for i, p in enumerate(harder) if p["result"] == "unexpected_force"]
    assert stopped and stopped[0] == len(harder) - 1 and len(harder) < len(DEEPER), tried
    # the ring around the estimate presses as deep as the deepest harder press within the range
    ring = [p for p in tried if p not in harder]
    assert ring and ring[0]["deeper_m"] == harder[-2]["deeper_m"], tried
    assert world.oracle.strap_latched()
    assert rig.peak_force_n == pytest.approx(FORCE_MAX, abs=8.0), rig.peak_force_n
    # the same buckle at 24 N (the world's range is 10-25 N): the soft press's ~35 N at the
    # wrist moves its button short of the release, a harder press lets it go
    world.sim.model.jnt_stiffness[world.sim.world.joint("buckle_button_slide")] *= 24.0 / 45.0
    outcome, events = rig.run(SEARCH)
    done = payload(events, "search", "done" if outcome == "succeeded" else "failed")
    assert outcome == "succeeded", done
    assert done["probe"]["lateral_m"] == done["probe"]["vertical_m"] == 0.0 and done["probe"]["deeper_m"] > 0, done
    assert world.oracle.strap_released()
    assert rig.peak_force_n <= FORCE_MAX + 5.0, rig.peak_force_n


def test_a_press_that_failed_after_the_strap_let_go_looks_and_is_not_pressed_again() -> None:
    # the strap lets go once the press is planned (as a press cut short for its force may have
    # pushed it through): the hand then presses where the button was, feels nothing and fails;
    # before it is retried the step's check looks, sees the buckle gone, and the step is done
    world = PlanningWorldFixture()
    world.go_to_station()
    world.place_from_truth("ctb", "restraint")
    rig = TaskRig(world)
    MOVED = {"object": "restraint", "step": "press", "min_move_m": 0.05, "vanish_ok": True}

    def let_go(events) -> None:
        if world.oracle.strap_latched() and any(e.source.endswith("press.plan") and e.name == "done" for e in events):
            world.oracle.wind_in_strap()

    step = ("press", "recovering_step", {
        "plan_type": "plan_step", "plan_params": {"step": "press", "object": "restraint", "waypoint_set": "press_button"},
        "execute_type": "execute_step", "execute_params": {"step": "press"},
        "check_type": "verify_moved", "check_params": MOVED, "look_type": "verify_moved", "look_params": MOVED})
    outcome, events = rig.run(step, on_tick=let_go)
    failed = [e.payload for e in events if e.source.endswith("press.execute") and e.name == "failed"]
    assert failed and failed[0]["reason"] == "unexpected_force", failed  # pressed where the button was: nothing
    assert outcome == "succeeded", [(e.source, e.name) for e in events]
    assert [e.name for e in events if e.source.endswith("press.look_first")] == ["done"]
    assert sum(e.source.endswith("press.execute") and e.name == "done" for e in events) == 0  # never pressed again
    assert sum(e.source.endswith("press.plan") and e.name == "done" for e in events) == 1


LOW_M = 0.02  # the restraint's template this much low: a marker misplaced on its face


def test_a_search_whose_estimate_met_the_housing_still_presses_the_ring_harder() -> None:
    # a stiff (24 N) buckle under a template 2 cm low: the harder press at the estimate meets
    # the housing and ends the escalation on its first rung; the ring still presses at that
    # rung (the soft press moves a 24 N button short of its release), and the probe 2 cm up,
    # on the true button, lets the strap go
    spec = WorldSpec()
    world = PlanningWorldFixture(spec=replace(spec, restraint=replace(spec.restraint, buckle_force_n=24.0)))
    world.go_to_station()
    world.place_from_truth("ctb")
    true = world.oracle.object_pose("restraint")
    world.scene.on_upsert(SimpleNamespace(object="restraint", template="restraint_buckle", stamp=world.clock.now(),
                                          pose=Pose(true.position - [0.0, 0.0, LOW_M], true.quaternion)))
    rig = TaskRig(world)
    first_rung = [0.012, 0.016]
    search = ("search", "tactile_search", {**SEARCH[2], "rings": 2, "max_probes": 12, "deeper_m": first_rung})
    outcome, events = rig.run(
        ("plan", "plan_step", {"step": "press", "object": "restraint", "waypoint_set": "press_button"}), search)
    end = payload(events, "search", "done" if outcome == "succeeded" else "failed")
    assert outcome == "succeeded", end
    assert world.oracle.strap_released()
    assert end["probe"]["vertical_m"] == pytest.approx(LOW_M) and end["probe"]["lateral_m"] == 0.0, end
    assert end["probe"]["deeper_m"] == first_rung[0], end
    assert rig.peak_force_n <= FORCE_MAX + 8.0, rig.peak_force_n  # the presses stopped at the limit


def test_a_press_stopped_for_its_force_every_time_goes_to_the_search_before_asking() -> None:
    # every execution fails (a press at an estimate that meets the housing): replanned and
    # retried twice, then the recovery runs instead of a help request; it ends done and the
    # check that follows passes
    spec = BlockSpec("press_only")
    spec.add("press", "recovering_step", plan_type="relay", execute_type="relay", execute_params={"outcome": "failed"},
             check_type="relay", recover_type="relay")
    spec.connect("self.start", "press.start").connect("press.succeeded", "self.succeeded").connect("press.failed", "self.failed")
    clock = ManualClock()
    engine = Engine(build(spec, "press_only", REGISTRY), clock)
    events = []
    engine.on_event(events.append)
    engine.start()
    while not engine.finished and not engine.pending_help() and clock.now() < 10.0:
        engine.tick()
        clock.advance(0.05)
    executed = [e.name for e in events if e.source.endswith("press.execute")]
    assert engine.outcome == "succeeded" and not engine.pending_help(), (engine.outcome, engine.pending_help())
    assert executed == ["failed"] * 3, executed
    assert [e.name for e in events if e.source.endswith("press.recover")] == ["done"]
