"""The operator-action table and the e-stop protocol on a real engine, scene and robot: an
action a help request does not offer is refused before anything changes; a reset is taken only
for the pending e-stop and only once the robot's faults clear."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from flight.affordance.scene import PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.dispatcher import Rejected
from flight.estop import EStop
from flight.operator_actions import OperatorActions
from flight.perception.dictionary import load_dictionary
from flight.recording import FlightRecorder
from flight.robot.sim.faults import JointFault
from flight.robot.sim.model import robot_mjcf
from flight.taskforce import BlockSpec, Engine, build
from flight.topics import TopicBus
from shared.operator_vocabulary import ESTOP_RESPONSES, Action
from shared.protocol import Event, HelpRequest, Message, OperatorAction
from shared.states import ElementState
from tests.robot.conftest import Rig, make_rig
from tests.taskforce.helpers import REG

OBJECTS = Path(__file__).resolve().parents[2] / "ops" / "objects.yaml"


class Sink:
    """What the e-stop sends down and asks, in order."""

    def __init__(self) -> None:
        self.sent: list[Message] = []
        self.asked: list[tuple[str, str, str, dict[str, Any], list[str]]] = []

    def send(self, message: Message, priority: int) -> None:
        self.sent.append(message)

    def ask(self, *request: Any) -> None:
        self.asked.append(request)


def _engine(rig: Rig) -> Engine:
    spec = BlockSpec("job").add("work", "counter", ticks=1_000_000).connect("self.start", "work.start")
    engine = Engine(build(spec, "job", REG), rig.clock)
    engine.start()
    engine.tick()
    return engine


@pytest.fixture
def rig() -> Rig:
    # a joint fault whose cause lasts 1 s: a reset before then is refused by the robot itself
    r = make_rig(faults=(JointFault(joint="l_joint1", at_s=0.1, persist_for=1.0),))
    yield r
    r.sim.close()


def test_the_table_refuses_an_answer_the_request_does_not_offer(rig: Rig, tmp_path: Path) -> None:
    engine = _engine(rig)
    work = engine.by_path["job.work"]
    req = engine.request_help(work, "stuck", {}, (Action.RETRY.value, Action.ABORT.value))
    scene = PlanningScene(TemplateLibrary(), TopicBus())
    dictionary = load_dictionary(OBJECTS)
    scene.place("restraint", dictionary.objects["restraint"].template, [0.8, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0)
    recorder = FlightRecorder(tmp_path, "test", mujoco.MjModel.from_xml_string(robot_mjcf()))
    sink = Sink()
    actions = OperatorActions(lambda: engine, EStop(rig.robot, rig.clock, sink.send, sink.ask), scene,
                              dictionary, recorder, rig.clock)
    try:
        assert set(actions.table) == set(Action)  # every action has its one answer
        before = scene.offset("restraint")
        for correction in (OperatorAction("adjust", request=req.id, params={"object": "restraint", "dz": 0.01}),
                           OperatorAction("place", request=req.id, params={"object": "ctb", "position": [0.9, 0.0, 1.0]})):
            with pytest.raises(Rejected, match=r"accepts \['retry', 'abort'\], not '(adjust|place)'"):
                actions.answer(correction, None)  # type: ignore[arg-type]
        after = scene.offset("restraint")
        assert np.allclose(after.translation, before.translation) and "ctb" not in scene  # nothing changed
        assert req.id in engine.help
        actions.answer(OperatorAction("retry", request=req.id), None)  # type: ignore[arg-type]
        assert req.id not in engine.help and work.state is ElementState.RUNNING
        actions.answer(OperatorAction("pause"), None)  # type: ignore[arg-type]
        assert engine.root.state is ElementState.PAUSED
    finally:
        recorder.close()


def test_a_reset_clears_only_the_pending_estop_and_only_once_the_robot_can(rig: Rig) -> None:
    engine = _engine(rig)
    sink = Sink()
    estop = EStop(rig.robot, rig.clock, sink.send, sink.ask)
    with pytest.raises(Rejected, match="no e-stop to reset"):
        estop.reset(engine, "")
    rig.robot.advance(0.3)
    fault = rig.robot.fault_state()
    assert fault.estop
    estop.trip(engine, fault.faults, "mission")
    assert estop.pending == "estop1" and engine.root.state is ElementState.PAUSED
    assert [m.name for m in sink.sent if isinstance(m, Event)] == ["estop"]
    assert sink.asked[0][0] == "estop1" and sink.asked[0][4] == list(ESTOP_RESPONSES)
    with pytest.raises(Rejected, match="reset or abort first"):
        estop.guard(Action.RESUME)
    estop.guard(Action.ABORT)
    with pytest.raises(Rejected, match="h7 is not the pending e-stop"):
        estop.reset(engine, "h7")
    with pytest.raises(Rejected, match="still present") as refused:
        estop.reset(engine, "estop1")  # the joint's fault has not cleared yet
    assert refused.value.code == "failed" and estop.pending == "estop1"
    assert engine.root.state is ElementState.PAUSED
    rig.robot.advance(1.0)
    estop.reset(engine, "estop1")
    assert estop.pending is None and engine.root.state is ElementState.RUNNING
    assert [m.name for m in sink.sent if isinstance(m, Event)] == ["estop", "estop_cleared"]
    assert estop.end() is None and estop.reason == ""  # an abort with no e-stop pending says nothing of one


def test_while_estopped_only_reset_and_abort_are_taken_and_an_abort_says_why(rig: Rig, tmp_path: Path) -> None:
    engine = _engine(rig)
    sink = Sink()
    estop = EStop(rig.robot, rig.clock, sink.send, sink.ask)
    recorder = FlightRecorder(tmp_path, "test", mujoco.MjModel.from_xml_string(robot_mjcf()))
    actions = OperatorActions(lambda: engine, estop, PlanningScene(TemplateLibrary(), TopicBus()),
                              load_dictionary(OBJECTS), recorder, rig.clock)
    try:
        rig.robot.advance(0.3)
        estop.trip(engine, rig.robot.fault_state().faults)
        engine.resume(engine.root.path)  # as if something had resumed it: the guard alone must refuse
        with pytest.raises(Rejected, match=r"e-stopped \(estop1\)"):
            actions.answer(OperatorAction("pause"), None)  # type: ignore[arg-type]
        assert engine.root.state is ElementState.RUNNING
        actions.answer(OperatorAction("abort", request="estop1"), None)  # type: ignore[arg-type]
        assert estop.pending is None and engine.root.state is ElementState.ABORTED
        assert estop.reason == "estop (estop1), then aborted by the operator"
    finally:
        recorder.close()
