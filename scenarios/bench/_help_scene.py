"""A mission's downlink as the flight makes it, without running the mission (for the station's
web tests and benchmark): the real remove-ctb Block's tree, and help requests made by the
flight's own code (:mod:`flight.help_view`) in the flight world with the restraint's marker
displaced, the robot standing at the rack and the perception chain filling a planning scene
from rendered frames. The world's oracle is kept for checks only, never put in a message."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.autonomy import PERCEPTION
from flight.downlink import SNAPSHOT_QUALITY
from flight.help_view import camera_view, snapshot_jpeg
from flight.perception.chain import PerceptionChain
from flight.task_library import MISSION_FILE
from flight.taskforce import REGISTRY, build, load_spec
from flight.taskforce.block import Block
from flight.stations import load_stations
from flight.robot.sim.faults import MarkerDisplaced
from flight.robot.sim.oracle import WorldOracle
from flight.topics import TopicBus
from shared.operator_vocabulary import DEFAULT_RESPONSES, TASK_RESPONSES
from shared.protocol import HelpRequest
from scenarios.bench.perception import FlightWorld

# the restraint marker 2 cm low (as tests/flight/test_mission_inprocess.py's DISPLACED)
DISPLACED = (MarkerDisplaced(3, offset_m=(0.0, 0.0, -0.020)),)


@dataclass
class HelpScene:
    adjust: HelpRequest  # the press missed: the restraint's template 2 cm off, adjust offered
    place: HelpRequest  # the restraint's template gone from the scene: place offered
    oracle: WorldOracle


def help_scene(t: float = 88.7) -> HelpScene:
    world = FlightWorld(faults=DISPLACED)
    try:
        world.go(load_stations()["rack_front"], 1.0)
        bus = TopicBus()
        scene = PlanningScene(TemplateLibrary(), bus)
        chain = PerceptionChain(bus, world.robot, world.clock, world.dictionary, PERCEPTION)
        for _ in range(40):  # 2 s at the flight's tick
            chain.poll()
            world.robot.advance(0.05)
        frame = world.robot.capture("head_left")
        jpeg = snapshot_jpeg(frame, SNAPSHOT_QUALITY)
        context = {"tried": [{"event": "press", "result": "not_released"}],
                   "estimates": {"restraint": {"position": [round(float(v), 4) for v in scene.get("restraint").pose.position]}}}
        adjust = HelpRequest("h1", "remove_ctb.press_buckle", "the buckle did not release after the tactile search",
                             context, [a.value for a in DEFAULT_RESPONSES], jpeg, t,
                             camera_view(frame, scene, world.dictionary))
        scene.on_remove("restraint")
        place = HelpRequest("h2", "remove_ctb.look", "no template of restraint: its marker is not seen",
                            {"tried": ["look"]}, [a.value for a in TASK_RESPONSES], jpeg, t,
                            camera_view(frame, scene, world.dictionary))
        return HelpScene(adjust, place, world.oracle)
    finally:
        world.sim.close()


def mission_tree() -> tuple[list[tuple[str, str, str, int]], list[tuple[str, str, str, str, int]]]:
    """The remove-ctb Block's elements and subscriptions, as the flight's snapshot lists them."""
    root = build(load_spec(MISSION_FILE, REGISTRY), "remove_ctb", REGISTRY, {"slot": "lower-middle"})
    elements: list[tuple[str, str, str, int]] = []
    edges: list[tuple[str, str, str, str, int]] = []

    def walk(el: Any, prefix: str) -> None:
        path = f"{prefix}.{el.name}" if prefix else el.name
        elements.append((path, el.type_name, el.kind, 0))
        if isinstance(el, Block):
            for s in el.subscriptions:
                def full(n: str) -> str:
                    return path if n == "self" else f"{path}.{n}"

                edges.append((full(s.source), s.event, full(s.target), s.handler, int(s.autonomy)))
            for c in el.children.values():
                walk(c, path)

    walk(root, "")
    return elements, edges
