"""Help requests as the flight makes them, without a mission: the flight world with the
restraint's marker displaced, the robot standing at the rack, the perception chain filling a
planning scene from rendered frames, and the flight's own snapshot and camera view
(:mod:`flight.help_view`). The world's oracle is kept for the tests' checks only."""

from __future__ import annotations

from dataclasses import dataclass

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.autonomy import PERCEPTION, SNAPSHOT_QUALITY, load_stations
from flight.help_view import camera_view, snapshot_jpeg
from flight.perception.chain import PerceptionChain
from flight.robot.sim.faults import MarkerDisplaced
from flight.robot.sim.oracle import WorldOracle
from flight.topics import TopicBus
from shared.operator_vocabulary import DEFAULT_RESPONSES, TASK_RESPONSES
from shared.protocol import HelpRequest
from tests.perception.flight_world import FlightWorld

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
