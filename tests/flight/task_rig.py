"""Mission Tasks run one block at a time on the simulated robot at the rack (the planning
world fixture), in the real TaskForce engine with the robot's services. The oracle stands in
for perception: each tick the true object poses go on the flight bus as the chain would put
its filtered poses (the Tasks judge by what they read there, as in flight)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from flight.perception.messages import ObjectPose, object_pose_topic
from flight.robot.sim.world_spec import WorldSpec
from flight.slots import load_slots
from flight.stations import load_stations
from flight.task_library.memory import StepMemory
from flight.task_library.services import Services
from flight.taskforce import REGISTRY, BlockSpec, ElementEvent, Engine, build
from flight.topics import TopicBus
from tests.planning.flight_world import PlanningWorldFixture

TICK_S = 0.05  # the flight loop's tick_dt
# the mission's own steps up to the hook on the front handle: the wrist tared free, the strap
# pressed free, the grasp planned and reached
HOOK_STEPS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("tare", "tare_wrist", {"side": "right"}),
    ("plan_press", "plan_step", {"step": "press", "object": "restraint", "waypoint_set": "press_button"}),
    ("press", "execute_step", {"step": "press"}),
    ("plan_grasp", "plan_step", {"step": "grasp", "object": "ctb", "waypoint_set": "front_handle_right", "last": 1}),
    ("grasp", "execute_step", {"step": "grasp"}),
)


class TaskRig:
    """The robot's services over a planning-world fixture, and a runner for small blocks."""

    def __init__(self, world: PlanningWorldFixture) -> None:
        self.world = world
        self.bus = TopicBus()
        self.services = Services(world.robot, world.clock, self.bus, world.scene, world.planner, None, {})  # type: ignore[arg-type]
        self.memory = StepMemory()  # what the steps learn, kept from one run to the next
        self.peak_force_n = 0.0  # the right wrist's, over the last run

    def run(self, *steps: tuple[str, str, dict[str, Any]], max_s: float = 300.0,
            on_tick: Callable[[list[ElementEvent]], None] | None = None,
            ends: dict[str, str] | None = None, unseen: tuple[str, ...] = ()) -> tuple[str | None, list[ElementEvent]]:
        """Run ``(name, type, params)`` steps in turn (each on the one before's end: a Task's
        ``done``, a Block's ``succeeded``); the block's outcome and the events. ``on_tick(events so far)`` after every tick (a test's
        change to the world at a moment of the run). ``ends`` maps the last step's
        outcomes to the rig's, in place of its ``done`` (``{"light": "succeeded", "heavy": "failed"}``).
        The ``unseen`` objects' poses are not put on the bus (markers hidden)."""
        spec = BlockSpec("rig")
        for name, type_, params in steps:
            spec.add(name, type_, **params)
            spec.connect(f"{name}.failed", "self.failed")
        ends_of_last = ends
        # a Task ends done, a Block succeeded
        ends = ["succeeded" if isinstance(REGISTRY.lookup(type_), BlockSpec) else "done" for _, type_, _ in steps]
        for (a, _, _), (b, _, _), end in zip(steps, steps[1:], ends):
            spec.connect(f"{a}.{end}", f"{b}.start")
        spec.connect("self.start", f"{steps[0][0]}.start")
        for outcome, rig_outcome in (ends_of_last or {ends[-1]: "succeeded"}).items():
            spec.connect(f"{steps[-1][0]}.{outcome}", f"self.{rig_outcome}")
        engine = Engine(build(spec, "rig", REGISTRY), self.world.clock, services=self.services, memory=self.memory)
        events: list[ElementEvent] = []
        engine.on_event(events.append)
        engine.start()
        t0 = self.world.clock.now()
        self.peak_force_n = 0.0
        while not engine.finished and self.world.clock.now() - t0 < max_s:
            engine.tick()
            self.world.robot.advance(TICK_S)
            self.peak_force_n = max(self.peak_force_n, float(np.linalg.norm(self.world.robot.wrist_wrench("right").force)))
            for obj in ("restraint", "ctb"):
                if obj in unseen:
                    continue
                pose = self.world.oracle.template_pose(obj)
                self.bus.publish(object_pose_topic(obj), ObjectPose(obj, pose, self.world.clock.now(), 8))
            if on_tick is not None:
                on_tick(events)
        return engine.outcome, events


def rig_at_rack(spec: WorldSpec | None = None) -> TaskRig:
    """The robot standing at ``rack_front`` in a world of ``spec``, the templates placed where the
    objects are, the map's slots and stations known: a rig for the mission's steps at the bag."""
    world = PlanningWorldFixture(spec=spec)
    world.go_to_station()
    world.place_from_truth("ctb", "restraint")
    rig = TaskRig(world)
    rig.services.slots.update(load_slots())
    rig.services.stations.update(load_stations())
    return rig


def payload(events: list[ElementEvent], source: str, name: str) -> dict[str, Any]:
    """The payload of the last ``name`` event of ``source`` (a path ending)."""
    found = [e for e in events if e.source.endswith(source) and e.name == name]
    assert found, [(e.source, e.name) for e in events]
    return dict(found[-1].payload)
