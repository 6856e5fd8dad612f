"""The step memory (flight/task_library/memory.py): owned by the engine, journaled with its Block, and
found again by a flight restarted after a crash (the journal cut where a SIGKILL would cut it)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.control.outcome import Outcome, Reason
from flight.perception.messages import ObjectPose, object_pose_topic
from flight.affordance.template import TemplateLibrary
from flight.planning.motion import Plan, Segment
from flight.robot.interface import HandPreset, JointTrajectory, Pose
from flight.robot.sim.model import ARM_JOINTS
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.world import OPS_DIR, build_world
from flight.task_library.affordance import _holding
from flight.task_library.memory import ContactPath, StepMemory, memory_of
from flight.taskforce import BlockSpec, ElementEvent, Engine, Param, Registry, Task, build, read_journal
from flight.topics import TopicBus
from shared.clock import ManualClock
from shared.states import ElementState as S
from tests.taskforce.helpers import REG as TASKFORCE_REG  # its counter Task

REG = Registry(parent=TASKFORCE_REG)
# full-precision values, as perception gives them: a restored reference is the one planned with
P1 = [2.174903367320818, 4.3781464764663935e-05, 1.2097273890248312]
P2 = [2.175203547146536, -0.00031728961761762903, 1.2095532004667677]
Q = [0.0001725877457733385, -0.0006243578609082152, -1.563512941335989e-05, -0.9999997900731151]  # facing -x


PRESS = TemplateLibrary().get("restraint_buckle").waypoint_set("press_button").waypoints[1]  # a contact motion
ELBOW_TURN_RAD = 0.3


@REG.register_task("record_plan")
class RecordPlan(Task):
    """What plan_step leaves in the step memory, without a planner: a plan made with the object
    at ``position``, of no motion or (``press``) of one contact segment that turns the right
    elbow from where it is."""

    outcomes = ("done", "failed")
    params = (Param("step", str, required=True), Param("object", str, "ctb"), Param("position", list, required=True),
              Param("press", bool, False))

    def setup(self) -> None:
        self.starts = 0

    def on_start(self, event: ElementEvent) -> str | None:
        self.starts += 1
        plan = Plan(Outcome("plan", Reason.SUCCESS, "", self.p["object"], "front_handle_right"),
                    self.p["object"], "front_handle_right", "right")
        if self.p["press"]:
            names = ARM_JOINTS["right"]
            state = self.services.robot.joint_state()
            q0 = np.array([state.get(n) for n in names])
            path = np.array([q0 + ELBOW_TURN_RAD * s * (np.arange(len(names)) == 3) for s in np.linspace(0, 1, 11)])
            traj = JointTrajectory(names, np.linspace(0.0, 4.0, 11), path)
            plan.segments.append(Segment(self.p["object"], PRESS, Pose.identity(), traj, path[-1], True, 0.0, 0.0))
        began = self.parent.start_event.t if self.parent is not None and self.parent.start_event is not None else None
        memory_of(self).planned(self.p["step"], plan, {self.p["object"]: Pose(np.array(self.p["position"]), np.array(Q))},
                                began)
        return "done"


def pull_block(check: str = "relay", **check_params) -> BlockSpec:
    """Two plans of the grasp (the second a replan), then a long pull, then a check of the grasp's
    reference."""
    spec = BlockSpec("pull_like")
    spec.add("grasp", "record_plan", step="grasp", position=P1)
    spec.add("regrasp", "record_plan", step="grasp", position=P2)
    spec.add("pull", "counter", ticks=40)
    spec.add("check", check, **check_params)
    spec.chain("grasp", "regrasp", "pull", "check")
    spec.connect("check.done", "self.succeeded")
    spec.connect("check.failed", "self.failed")
    return spec


def cut_after(journal: Path, path: str, state: S) -> None:
    """The journal as a SIGKILL right after ``path`` entered ``state`` leaves it."""
    lines = journal.read_bytes().splitlines(keepends=True)
    for i, line in enumerate(lines):
        rec = json.loads(line)
        if rec["k"] == "st" and rec["p"] == path and rec["s"] == int(state):
            journal.write_bytes(b"".join(lines[: i + 1]))
            return
    raise AssertionError(f"{path} never {state.name} in {journal}")


@pytest.fixture
def services() -> SimpleNamespace:
    return SimpleNamespace(bus=TopicBus())


def test_step_memory_round_trips_through_the_journal(tmp_path: Path, services):
    journal = tmp_path / "taskforce.jsonl"
    clock = ManualClock(10.0)
    memory = StepMemory()
    eng = Engine(build(pull_block(), "pull_like", REG), clock, journal=journal, services=services, memory=memory)
    eng.start()
    for _ in range(3):
        eng.tick()
        clock.advance(0.05)
    assert eng.by_path["pull_like.pull"].state is S.RUNNING
    kinds = [r["k"] for r in read_journal(journal)]
    assert kinds.count("smem") == 2  # one record per plan

    restored = StepMemory()
    Engine.restore(build(pull_block(), "pull_like", REG), ManualClock(20.0), journal, services=services,
                   memory=restored)
    assert restored.steps() == ["grasp"]
    assert list(restored.estimates("grasp")["ctb"].position) == P2  # the latest plan's, to the last bit
    assert list(restored.reference("grasp")["ctb"].position) == P1  # the replan did not move it
    assert list(restored.reference("grasp")["ctb"].quaternion) == Q
    assert memory.plan("grasp") is not None and restored.plan("grasp") is None  # plans are never trusted again

    # a memory handed to a new engine (the next teleoperated step) heads that engine's journal
    again = tmp_path / "next.jsonl"
    Engine(build(pull_block(), "pull_like", REG), clock, journal=again, memory=restored)
    carried = StepMemory()
    for rec in read_journal(again):
        if rec["k"] == "smem":
            carried.apply(rec["v"])
    assert list(carried.reference("grasp")["ctb"].position) == P1
    assert list(carried.estimates("grasp")["ctb"].position) == P2


def test_a_new_block_start_takes_a_new_reference():
    memory = StepMemory()
    plan = Plan(Outcome("plan", Reason.SUCCESS, "", "ctb", "s"), "ctb", "s", "right")
    memory.planned("grasp", plan, {"ctb": Pose(np.array(P1), np.array(Q))}, began=1.0)
    memory.planned("grasp", plan, {"ctb": Pose(np.array(P2), np.array(Q))}, began=1.0)
    assert list(memory.reference("grasp")["ctb"].position) == P1
    memory.planned("grasp", plan, {"ctb": Pose(np.array(P2), np.array(Q))}, began=5.0)  # the step ran again
    assert list(memory.reference("grasp")["ctb"].position) == P2


def test_a_broken_step_memory_record_names_what_is_wrong():
    memory = StepMemory()
    with pytest.raises(ValueError, match="string 'step'"):
        memory.apply({"estimates": {}})
    with pytest.raises(ValueError, match="pose of 'ctb' needs position"):
        memory.apply({"step": "grasp", "estimates": {"ctb": {"position": [1, 2], "quaternion": [1, 0, 0, 0]}}})
    assert memory.steps() == ["grasp"] and memory.estimates("grasp") == {}


def test_a_check_resumed_after_a_crash_finds_its_reference(tmp_path: Path, services):
    journal = tmp_path / "taskforce.jsonl"
    spec = pull_block("verify_moved", object="ctb", step="grasp", min_move_m=0.3, axis=[1.0, 0.0, 0.0],
                      axis_frame="object", settle_s=0.2, observe_s=2.0)
    clock = ManualClock(10.0)
    eng = Engine(build(spec, "pull_like", REG), clock, journal=journal, services=services, memory=StepMemory())
    eng.start()
    for _ in range(3):
        eng.tick()
        clock.advance(0.05)
    cut_after(journal, "pull_like.pull", S.RUNNING)  # SIGKILL in the pull

    clock = ManualClock(30.0)  # the restarted flight, later
    services = SimpleNamespace(bus=TopicBus())
    eng = Engine.restore(build(spec, "pull_like", REG), clock, journal, services=services, memory=StepMemory())
    assert eng.pending_help() == [] and eng.by_path["pull_like.pull"].state is S.RUNNING
    for _ in range(100):  # the pull goes on, then the check starts
        if eng.by_path["pull_like.check"].state is not S.IDLE:
            break
        eng.tick()
        clock.advance(0.05)
    # the bag seen 0.35 m out of the rack along its own +x (the object frame's: its quaternion
    # turns it 180 deg about z, so out is -x in odom) from where the grasp first saw it
    out = np.array(P1) + np.array([-0.35, 0.0, 0.0])
    for _ in range(60):
        services.bus.publish(object_pose_topic("ctb"), ObjectPose("ctb", Pose(out, np.array(Q)), clock.now(), 5))
        eng.tick()
        clock.advance(0.05)
        if eng.finished:
            break
    assert eng.outcome == "succeeded", [(r["p"], r.get("ev")) for r in read_journal(journal) if r.get("o") == "failed"]


def test_a_motion_cut_by_a_crash_is_planned_again_without_asking(tmp_path: Path):
    """execute_step (not safe to repeat) restored after a SIGKILL mid-motion: it fails
    ``interrupted`` and its watcher plans again from where the arm is; nobody is asked."""
    clock = ManualClock()
    robot = MujocoRobot(Simulation(build_world(OPS_DIR / "objects.yaml", OPS_DIR / "map.yaml")), clock)
    services = SimpleNamespace(robot=robot, planner=SimpleNamespace(kin=None), clock=clock)
    spec = BlockSpec("grasp_like")
    spec.add("step", "supervised_step", plan_type="record_plan", plan_params={"step": "grasp", "position": P1},
             execute_type="execute_step", execute_params={"step": "grasp"})
    spec.connect("self.start", "step.start").connect("step.succeeded", "self.succeeded")
    spec.connect("step.failed", "self.failed")
    journal = tmp_path / "taskforce.jsonl"
    eng = Engine(build(spec, "grasp_like", REG), clock, journal=journal, services=services, memory=StepMemory())
    eng.start()
    eng.run_until_idle(50)
    assert eng.outcome == "succeeded"
    cut_after(journal, "grasp_like.step.execute", S.RUNNING)  # SIGKILL while the arm moved

    eng = Engine.restore(build(spec, "grasp_like", REG), clock, journal, services=services, memory=StepMemory())
    eng.run_until_idle(50)
    assert eng.pending_help() == [] and eng.outcome == "succeeded"
    failed = [r["ev"]["p"] for r in read_journal(journal) if r["k"] == "st" and r["p"] == "grasp_like.step.execute"
              and r.get("o") == "failed"]
    assert [f["reason"] for f in failed] == ["interrupted"]
    assert eng.by_path["grasp_like.step.plan"].starts == 1  # planned again after the restart, not resumed


def test_a_press_cut_by_a_crash_backs_out_the_way_it_came_and_leaves_it_to_the_check(tmp_path: Path):
    clock = ManualClock()
    robot = MujocoRobot(Simulation(build_world(OPS_DIR / "objects.yaml", OPS_DIR / "map.yaml")), clock)
    services = SimpleNamespace(robot=robot, planner=SimpleNamespace(kin=None, limits=_limits), clock=clock)

    def spec(press: bool, check: str) -> BlockSpec:
        spec = BlockSpec("press_like")
        spec.add("step", "supervised_step", plan_type="record_plan",
                 plan_params={"step": "press", "object": "restraint", "position": P1, "press": press},
                 execute_type="execute_step", execute_params={"step": "press"}, check_type=check)
        spec.connect("self.start", "step.start").connect("step.succeeded", "self.succeeded")
        return spec.connect("step.failed", "self.failed")

    journal = tmp_path / "taskforce.jsonl"
    eng = Engine(build(spec(True, "relay"), "press_like", REG), clock, journal=journal, services=services,
                 memory=StepMemory())
    names = ARM_JOINTS["right"]
    start = np.array([robot.joint_state().get(n) for n in names])
    eng.start()
    for _ in range(60):  # the finger set, then half the motion
        eng.tick()
        robot.advance(0.05)
    here = np.array([robot.joint_state().get(n) for n in names])
    assert ELBOW_TURN_RAD * 0.3 < here[3] - start[3] < ELBOW_TURN_RAD * 0.9, here - start
    robot.stop()  # SIGKILL: nothing streams the motion any more, the controller holds

    ended: list[np.ndarray] = []
    # restored with a check that passes (the press had let the strap go): nothing is planned again
    eng = Engine.restore(build(spec(False, "relay"), "press_like", REG), clock, journal, services=services,
                         memory=StepMemory())
    eng.on_event(lambda ev: ended.append(np.array([robot.joint_state().get(n) for n in names]))
                 if ev.source == "press_like.step.execute" and ev.name in ("done", "failed") else None)
    for _ in range(200):
        if eng.finished:
            break
        eng.tick()
        robot.advance(0.05)
    assert eng.outcome == "succeeded" and eng.pending_help() == []
    (done,) = [r["ev"]["p"] for r in read_journal(journal)
               if r.get("p") == "press_like.step.execute" and r.get("o") == "done" and "resumed" in r["ev"]["p"]]
    assert "backed out along its path" in done["resumed"], done
    assert np.max(np.abs(ended[0] - start)) < 0.02  # back where the contact motion began
    assert eng.by_path["press_like.step.plan"].starts == 0  # the check decided: no second press


def _limits(side: str):
    from flight.planning.trajectory import JointLimits
    from flight.robot.description import command_speeds

    group = ARM_JOINTS[side]
    return JointLimits(np.array(command_speeds(group)), np.full(len(group), 2.0))


def test_a_grasp_counts_as_held_only_when_its_pads_feel_what_the_waypoint_expects():
    grasp = ContactPath("grasp", "right", HandPreset.OPEN, HandPreset.POWER, ("index", "middle"), 0.3, ("a",),
                        np.zeros((2, 1)))
    assert _holding({"index": 0.2, "middle": 0.2}, grasp) == pytest.approx(0.4)
    assert _holding({"index": 0.2, "palm": 5.0}, grasp) is None  # not on the pads it closes with
    press = ContactPath("press", "right", HandPreset.POINT, None, (), 0.0, ("a",), np.zeros((2, 1)))
    assert _holding({"index": 30.0}, press) is None  # a pressing finger holds nothing: it may back out


class _Scene:
    """One object's template, placed (its pose last moved) at ``stamp``."""

    def __init__(self, stamp: float) -> None:
        self.inst = SimpleNamespace(pose=Pose(np.array(P1), np.array(Q)), stamp=stamp)

    def __contains__(self, name: str) -> bool:
        return name == "ctb"

    def get(self, name: str) -> SimpleNamespace:
        return self.inst

    def instances(self) -> dict[str, SimpleNamespace]:
        return {"ctb": self.inst}


def _planning_services(clock: ManualClock, scene: _Scene) -> tuple[SimpleNamespace, list[float]]:
    planned: list[float] = []  # when the planner was asked

    def plan_set(object: str, waypoint_set: str, state: object, **kw: object) -> Plan:
        planned.append(clock.now())
        return Plan(Outcome("plan", Reason.SUCCESS, "", object, waypoint_set), object, waypoint_set, "right")

    robot = SimpleNamespace(joint_state=lambda: None)
    return SimpleNamespace(scene=scene, planner=SimpleNamespace(plan_set=plan_set), robot=robot, recorder=None,
                           clock=clock, bus=TopicBus()), planned


def _replan_block(fresh_s: float) -> BlockSpec:
    spec = BlockSpec("grasp_like")
    spec.add("grasp", "record_plan", step="grasp", position=P1)  # the first plan (its motion then failed)
    spec.add("replan", "plan_step", step="grasp", object="ctb", waypoint_set="front_handle_right",
             fresh_s=fresh_s, wait_s=2.0)
    spec.chain("grasp", "replan")
    spec.connect("replan.done", "self.succeeded")
    spec.connect("replan.failed", "self.failed")
    return spec


def _run_replan(world: Callable[[ManualClock, _Scene, SimpleNamespace], None]) -> tuple[Engine, ManualClock, list[float]]:
    """The replan block with fresh_s 1 s, the bag last placed before it began; ``world`` changes
    what perception or the operator says after each tick."""
    clock = ManualClock(0.0)
    scene = _Scene(stamp=-0.2)
    services, planned = _planning_services(clock, scene)
    eng = Engine(build(_replan_block(1.0), "grasp_like", REG), clock, services=services, memory=StepMemory())
    eng.start()
    while not eng.finished and clock.now() < 10.0:
        eng.tick()
        clock.advance(0.05)
        world(clock, scene, services)
    return eng, clock, planned


@pytest.mark.parametrize("moved", [False, True], ids=["still", "moved"])
@pytest.mark.parametrize("sighted_at", [None, 1.5, 0.5])
def test_a_replan_waits_for_the_object_seen_after_the_failed_motion(sighted_at: float | None, moved: bool):
    # the bag was last seen before the replan began (a failed grasp may have dragged it): the
    # replan plans only on a sighting >= fresh_s after it began; with none it fails, never
    # planning on where the bag was. A bag that did not move keeps its template's stamp (the
    # scene is told only of moves): perception's filtered poses are the sightings
    def perceive(clock: ManualClock, scene: _Scene, services: SimpleNamespace) -> None:
        if sighted_at is not None and clock.now() >= sighted_at:  # perception keeps seeing it from then on
            services.bus.publish(object_pose_topic("ctb"), ObjectPose("ctb", scene.inst.pose, clock.now(), 5))
            if moved:
                scene.inst.stamp = clock.now()

    eng, clock, planned = _run_replan(perceive)
    if sighted_at is None:
        assert eng.outcome == "failed" and planned == [], (eng.outcome, planned)
        assert clock.now() == pytest.approx(3.05, abs=0.1)  # wait_s + fresh_s
    else:
        assert eng.outcome == "succeeded", eng.outcome
        assert planned[0] >= max(1.0, sighted_at) - 0.06 and planned[0] < max(1.0, sighted_at) + 0.2, planned


def test_a_replan_plans_on_the_operators_placement_made_after_it_began():
    def place(clock: ManualClock, scene: _Scene, services: SimpleNamespace) -> None:
        if clock.now() >= 1.2 and scene.inst.stamp < 0:
            scene.inst.stamp = clock.now()  # placed by the operator: perception never sees its marker

    eng, clock, planned = _run_replan(place)
    assert eng.outcome == "succeeded" and planned and planned[0] < 1.4, (eng.outcome, planned)


def test_a_replan_without_fresh_s_plans_on_the_template_as_it_is():
    clock = ManualClock(0.0)
    services, planned = _planning_services(clock, _Scene(stamp=-5.0))
    eng = Engine(build(_replan_block(0.0), "grasp_like", REG), clock, services=services, memory=StepMemory())
    eng.start()
    for _ in range(3):
        eng.tick()
        clock.advance(0.05)
    assert eng.outcome == "succeeded" and planned and planned[0] < 0.2, (eng.outcome, planned)
