"""Racks located by looking and slots checked free before a stow, on the real flight bus, AT
Supervisor (the object dictionary's templates) and planning scene, fed filtered object poses as
the Transform Supervisor publishes them: a rack's labels seen off the map's place move every
slot of that rack with them (and journal with the step memory); a bag seen in a slot's bay
fails the free check with its reason; the held bag does not count."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.geometry import compose, pose_from, rotation_of
from flight.perception.at_supervisor import ATSupervisor
from flight.perception.dictionary import load_dictionary
from flight.perception.messages import ObjectPose, object_pose_topic
from flight.robot.interface import Pose
from flight.slots import load_slots
from flight.task_library.memory import StepMemory
from flight.task_library.rack_frames import rack_of, slot_frame, slot_from_labels
from flight.task_library.services import Services
from flight.taskforce import REGISTRY, BlockSpec, ElementEvent, Engine, build
from flight.topics import TopicBus
from shared.clock import ManualClock

OPS = Path(__file__).resolve().parents[2] / "ops"
SLOTS = load_slots(OPS / "map.yaml")
# rack two as built: 3 cm along +x, 2 cm along -y of odom and turned 1.5 deg about its labels
SHIFT = Pose(np.array([0.03, -0.02, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))
TURN = Rotation.from_euler("z", 1.5, degrees=True)


def _labels_as_built() -> Pose:
    mapped = SLOTS["rack2-lower-middle"]
    return pose_from(np.asarray(mapped.position) + SHIFT.position, TURN * rotation_of(mapped))


def _run(task: str, params: dict[str, Any], seen: dict[str, Pose], memory: StepMemory | None = None
         ) -> tuple[str | None, list[ElementEvent], StepMemory, SimpleNamespace]:
    clock, bus = ManualClock(), TopicBus()
    scene = PlanningScene(TemplateLibrary(), bus)
    dictionary = load_dictionary(OPS / "objects.yaml")
    ATSupervisor(bus, dictionary, clock)
    perception = SimpleNamespace(knows=lambda obj: obj in dictionary.objects)  # what the chain answers
    services = Services(None, clock, bus, scene, None, perception, {}, SLOTS)  # type: ignore[arg-type]
    spec = BlockSpec("rig")
    spec.add("step", task, **params)
    spec.connect("self.start", "step.start").connect("step.done", "self.succeeded").connect("step.failed", "self.failed")
    memory = memory if memory is not None else StepMemory()
    engine = Engine(build(spec, "rig", REGISTRY), clock, services=services, memory=memory)
    events: list[ElementEvent] = []
    engine.on_event(events.append)
    rng = np.random.default_rng(5)
    engine.start()
    while not engine.finished and clock.now() < 10.0:
        for name, pose in seen.items():
            jitter = np.asarray(pose.position) + rng.uniform(-0.001, 0.001, 3)
            bus.publish(object_pose_topic(name), ObjectPose(name, Pose(jitter, pose.quaternion), clock.now(), 8))
        engine.tick()
        clock.advance(0.05)
    return engine.outcome, events, memory, SimpleNamespace(services=services, step_memory=memory)


def _payload(events: list[ElementEvent]) -> dict[str, Any]:
    return dict([e for e in events if e.source.endswith("step") and e.name in ("done", "failed")][-1].payload)


def test_labels_seen_off_the_map_carry_every_slot_of_their_rack_and_survive_the_journal() -> None:
    labels = _labels_as_built()
    outcome, events, memory, task = _run("locate_rack", {"slot": "rack2-upper-right"}, {"rack2": labels})
    assert outcome == "succeeded", events
    row = _payload(events)
    assert row["rack"] == "rack2" and row["by"] == "labels" and math.isclose(row["off_mm"], 36.1, abs_tol=1.5), row
    # every slot of rack two moved as the rack did (about its labels); rack one's stayed the map's
    for name in ("rack2-lower-middle", "rack2-upper-right", "rack2-lower-left"):
        frame, _ = slot_frame(task, name)
        mapped = SLOTS[name]
        lever = np.asarray(mapped.position) - np.asarray(SLOTS["rack2-lower-middle"].position)
        expected = np.asarray(SLOTS["rack2-lower-middle"].position) + SHIFT.position + TURN.apply(lever)
        assert np.allclose(frame.position, expected, atol=2e-3), (name, frame.position, expected)
        turn = rotation_of(frame) * rotation_of(mapped).inv()
        assert abs(math.degrees(turn.magnitude()) - 1.5) < 0.2, name
    assert np.allclose(slot_frame(task, "lower-middle")[0].position, SLOTS["lower-middle"].position)
    assert rack_of("rack2-upper-right") == "rack2" and rack_of("upper-right") == "rack1"
    restored = StepMemory()
    for change in memory.snapshot():
        restored.apply(change)
    assert np.allclose(restored.rack_pose("rack2").position, memory.rack_pose("rack2").position)
    unlocated = SimpleNamespace(services=task.services, step_memory=StepMemory())
    assert np.allclose(slot_frame(unlocated, "rack2-lower-left")[0].position, SLOTS["rack2-lower-left"].position)


def test_a_rack_without_labels_is_the_maps_and_labels_far_off_are_not_this_racks() -> None:
    outcome, events, memory, _ = _run("locate_rack", {"slot": "lower-right"}, {})
    assert outcome == "succeeded" and _payload(events)["by"] == "map" and memory.rack_pose("rack1") is None
    far = compose(Pose(np.array([0.4, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0])), _labels_as_built())
    outcome, events, memory, _ = _run("locate_rack", {"slot": "rack2-lower-middle"}, {"rack2": far})
    assert outcome == "failed" and _payload(events)["reason"] == "rack_not_where_mapped", _payload(events)
    assert memory.rack_pose("rack2") is None


def test_slot_from_labels_is_the_rigid_move_of_the_rack() -> None:
    mapped_labels, slot = SLOTS["rack2-lower-middle"], SLOTS["rack2-upper-left"]
    assert np.allclose(slot_from_labels(mapped_labels, mapped_labels, slot).position, slot.position)
    moved = slot_from_labels(_labels_as_built(), mapped_labels, slot)
    assert not np.allclose(moved.position, slot.position, atol=0.01)


def _bag_in(slot: str, ahead_m: float = -0.3, up_m: float = 0.21) -> Pose:
    """A bag's template pose ``ahead_m`` out of ``slot``'s front (negative: in the bay), facing out."""
    frame = SLOTS[slot]
    return pose_from(compose(frame, Pose(np.array([ahead_m, 0.0, up_m]), np.array([1.0, 0.0, 0.0, 0.0]))).position,
                     rotation_of(frame))


def test_a_bag_in_the_bay_fails_the_free_check_and_the_held_bag_does_not_count() -> None:
    params = {"slot": "rack2-lower-middle", "ignore": ["ctb"], "settle_s": 0.5, "observe_s": 1.5}
    outcome, events, _, _ = _run("verify_slot_free", params, {"bag_rack2_lower_middle": _bag_in("rack2-lower-middle")})
    row = _payload(events)
    assert outcome == "failed" and row["reason"] == "slot_occupied" and row["bag"] == "bag_rack2_lower_middle", row
    assert "rack2-lower-middle is not free" in row["detail"] and "never pushed into" in row["detail"], row
    # the held bag, even drawn into the bay's front, and a bag in the next bay leave it free
    outcome, events, memory, _ = _run("verify_slot_free", params, {"ctb": _bag_in("rack2-lower-middle", 0.1),
                                                                  "bag_rack2_lower_left": _bag_in("rack2-lower-left")})
    assert outcome == "succeeded" and _payload(events)["bag"] is None, _payload(events)
    outcome, events, _, _ = _run("verify_slot_free", {**params, "ignore": []}, {"ctb": _bag_in("rack2-lower-middle", 0.1)})
    assert outcome == "failed" and _payload(events)["bag"] == "ctb"
