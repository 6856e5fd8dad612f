"""The inspect_slot Task on the real flight bus, AT Supervisor (the object dictionary's
templates) and planning scene, fed filtered object poses as the Transform Supervisor publishes
them: what lies in the slot's bay is that slot's finding, with its pose and how sure; nothing
seen is an answer; the findings survive the step memory's journal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.geometry import pose_from
from flight.perception.at_supervisor import ATSupervisor
from flight.perception.dictionary import load_dictionary
from flight.perception.messages import ObjectPose, object_pose_topic
from flight.slots import load_slots
from flight.task_library.memory import StepMemory
from flight.task_library.services import Services
from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from flight.topics import TopicBus
from shared.clock import ManualClock

OPS = Path(__file__).resolve().parents[2] / "ops"


def _inspect(slot: str, seen: dict[str, list[float]], *, jitter_m: float = 0.002,
             memory: StepMemory | None = None, every: int = 1, yaw_deg: float = 180.0) -> tuple[str | None, StepMemory]:
    """Run inspect_slot on ``slot`` while the objects of ``seen`` (name -> position) are seen
    every ``every``-th tick (positions jittered by up to ``jitter_m``)."""
    clock, bus = ManualClock(), TopicBus()
    scene = PlanningScene(TemplateLibrary(), bus)
    ATSupervisor(bus, load_dictionary(OPS / "objects.yaml"), clock)
    services = Services(None, clock, bus, scene, None, None, {}, load_slots(OPS / "map.yaml"))  # type: ignore[arg-type]
    spec = BlockSpec("rig")
    spec.add("look", "inspect_slot", slot=slot, settle_s=0.5, observe_s=2.0)
    spec.connect("self.start", "look.start").connect("look.done", "self.succeeded").connect("look.failed", "self.failed")
    memory = memory if memory is not None else StepMemory()
    engine = Engine(build(spec, "rig", REGISTRY), clock, services=services, memory=memory)
    rng = np.random.default_rng(3)
    facing = Rotation.from_euler("z", yaw_deg, degrees=True)
    engine.start()
    tick = 0
    while not engine.finished and clock.now() < 10.0:
        if tick % every == 0:
            for name, position in seen.items():
                p = np.asarray(position) + rng.uniform(-jitter_m, jitter_m, 3)
                bus.publish(object_pose_topic(name), ObjectPose(name, pose_from(p, facing), clock.now(), 8))
        engine.tick()
        clock.advance(0.05)
        tick += 1
    return engine.outcome, memory


def test_the_bag_in_the_slots_bay_is_its_finding_with_pose_and_spread() -> None:
    # the ctb in lower-middle is in view too (the next bay): it is not lower-left's
    outcome, memory = _inspect("lower-left", {"bag_lower_left": [2.18, 0.86, 1.21], "ctb": [2.175, 0.0, 1.21]})
    assert outcome == "succeeded"
    row = memory.findings()["lower-left"]
    assert row["bag"] == "bag_lower_left" and "others" not in row, row
    assert np.allclose(row["position"], [2.18, 0.86, 1.21], atol=0.002), row
    assert abs(abs(row["yaw_deg"]) - 180.0) < 0.1, row
    assert 30 <= row["sightings"] <= 41 and row["samples"] == 8, row  # 2 s of 20 Hz poses after settling
    assert 0.5 < row["spread_mm"] <= 3.5, row  # the farthest jittered pose from the median


def test_nothing_seen_in_the_bay_is_no_bag_and_a_few_sightings_are_not_enough() -> None:
    # a bag of the upper shelf is above lower-left's bay, not in it
    outcome, memory = _inspect("lower-left", {"bag_upper_left": [2.175, 0.87, 2.04]})
    assert outcome == "succeeded" and memory.findings() == {"lower-left": {"bag": None}}
    # a bag glimpsed twice in the 2 s look (fewer than the 3 sightings asked) is not reported
    outcome, memory = _inspect("lower-left", {"bag_lower_left": [2.18, 0.86, 1.21]}, every=20)
    assert outcome == "succeeded" and memory.findings() == {"lower-left": {"bag": None}}
    # an estimate turned 60 deg from the slot's heading (a marker misread in clutter) is no bag's
    outcome, memory = _inspect("lower-left", {"bag_lower_left": [2.18, 0.86, 1.21]}, yaw_deg=120.0)
    assert outcome == "succeeded" and memory.findings() == {"lower-left": {"bag": None}}
    # turned 20 deg (the most the world turns a bag in its bay) it is
    outcome, memory = _inspect("lower-left", {"bag_lower_left": [2.18, 0.86, 1.21]}, yaw_deg=200.0)
    assert memory.findings()["lower-left"]["bag"] == "bag_lower_left"


def test_findings_survive_the_journal_and_a_bad_slot_fails() -> None:
    _, memory = _inspect("upper-middle", {"bag_upper_middle": [2.2, 0.01, 2.04]})
    changes = list(memory.snapshot())
    restored = StepMemory()
    for change in changes:
        restored.apply(change)
    assert restored.findings() == memory.findings() and restored.findings()["upper-middle"]["bag"] == "bag_upper_middle"
    outcome, memory = _inspect("attic", {})
    assert outcome == "failed" and memory.findings() == {}
