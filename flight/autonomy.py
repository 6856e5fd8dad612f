"""The flight side's autonomy, wired: perception, planning scene, planner, TaskForce engine,
recording, and the mission's commands on the dispatcher.

One loop drives it (``flight.__main__``): ``app.poll()`` delivers commands and operator actions,
:meth:`Autonomy.tick` runs one engine tick, lets ``tick_dt`` of robot time pass while a Task is
running, feeds the perception chain and sends the compact reports down."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml

from flight.affordance.scene import OffsetRejected, PlacementRejected, PlanningScene
from flight.affordance.template import TemplateLibrary
from flight.compute import ComputeMeter
from flight.app import PRIORITY_BULK, PRIORITY_CONTROL, PRIORITY_REPORT, FlightApp
from flight.dispatcher import Rejected
from flight.help_view import camera_view, snapshot_jpeg
from flight.perception.chain import PerceptionChain
from flight.perception.dictionary import load_dictionary
from flight.perception.messages import MARKERS_TOPIC, SCENE_REMOVE, SCENE_UPSERT
from flight.planning.kinematics import Kinematics
from flight.planning.motion import MotionPlanner
from flight.planning.world import PlanningWorld, load_map
from flight.recording import FlightRecorder
from flight.robot.hands import preset_targets
from flight.robot.interface import HandPreset, Pose, RobotFault, RobotInterface
from flight.robot.joints import HAND_JOINTS
from flight.robot.sim.model import robot_mjcf
from flight.robot.sim.pacer import WORK_RATE
from flight.slots import load_slots
from flight.taskforce import REGISTRY, BlockSpec, Engine, OperatorError, Task, build
from flight.taskforce.block import DefinitionError
from flight.taskforce.help import HelpRequest as TaskHelp
from flight.taskforce.operator import apply as apply_operator
from flight.taskforce.render import graph
from flight.taskforce.report import StateReporter, snapshot_of
from flight.procedure_commands import ProcedureCommands
from flight.procedures import ProcedureLibrary
from flight.tasks import MISSION_FILE
from flight.tasks.memory import StepMemory
from flight.tasks.services import Services
from flight.topics import TopicBus
from shared.clock import Clock, SharedClock
from shared.operator_vocabulary import AUTONOMY_LEVELS, ESTOP_RESPONSES, Action, AutonomyLevel
from shared.params import Param
from shared.protocol import CameraView, Command, Event, FinalReport, HelpRequest, OperatorAction
from shared.states import ElementState

__all__ = ["Autonomy", "TELEOP_STEPS", "load_stations"]

log = logging.getLogger("flight.autonomy")
ROOT = Path(__file__).resolve().parents[1]
OPS = ROOT / "ops"
DEFAULT_SLOT = "lower-middle"  # remove-ctb without a slot: the paper's bag
BUILTIN_MISSION = "remove_ctb"  # the Block the remove-ctb command runs
# The chain runs all through the mission: templates follow what moves (the released strap, the
# bag), and a template whose markers are gone for stale_after (the strap swung away) leaves the scene.
PERCEPTION = {"rate_hz": 2.5, "window": 8, "max_age": 2.5, "min_samples": 3, "stale_after": 3.0}
SNAPSHOT_QUALITY = 55
REPORT_PERIOD_S = 2.0  # a batch of state changes goes down this long after its first change

# The teleoperation baseline's steps: the mission's pieces, commanded one at a time from the ground
# ("$slot": the bay the step command names, as the mission's command does).
_PRESS = {"step": "press", "object": "restraint", "waypoint_set": "press_button"}
_GRASP = {"step": "grasp", "object": "ctb", "waypoint_set": "front_handle_right", "last": 1}


def _act(plan: dict[str, Any], step: str) -> tuple[str, dict[str, Any]]:
    return "supervised_step", {"plan_type": "plan_step", "plan_params": plan,
                               "execute_type": "execute_step", "execute_params": {"step": step}}


TELEOP_STEPS: dict[str, tuple[str, dict[str, Any]]] = {
    "move_to_rack": ("move_near_object", {"station": "rack_front", "slot": "$slot", "stand_off": [0.5, -0.25, 180.0]}),
    "look": ("wait_for_templates", {"objects": ["restraint", "ctb"], "timeout_s": 20.0}),
    "approach": ("move_near_object", {"station": "rack_front", "object": "ctb", "stand_off": [0.825, -0.25, 180.0],
                                      "max_move_m": 0.5}),
    "press_buckle": _act(_PRESS, "press"),
    "verify_release": ("verify_moved", {"object": "restraint", "step": "press", "min_move_m": 0.05, "vanish_ok": True}),
    "grasp_handle": _act(_GRASP, "grasp"),
    "verify_grasp": ("verify_touch", {"side": "right", "pads": ["index", "middle", "ring", "little", "palm"],
                                      "min_n": 1.0, "min_pads": 2}),
    "pull_bag": ("pull_near_object", {"station": "pull_out", "object": "ctb", "reference_step": "grasp",
                                      "stand_off": [1.275, -0.25, 180.0], "template": "ctb",
                                      "waypoint_set": "front_handle_right"}),
    "verify_bag_moved": ("verify_moved", {"object": "ctb", "step": "grasp", "min_move_m": 0.3, "axis": [1.0, 0.0, 0.0],
                                          "axis_frame": "object"}),
    "carry_clear": ("move_near_object", {"station": "carry_clear", "object": "ctb", "reference_step": "grasp",
                                         "stand_off": [1.625, -0.25, 180.0], "speed": 0.4, "square_to": "$slot",
                                         "turn_about": [0.17, 0.0]}),
}


def load_stations(path: Path = OPS / "map.yaml") -> dict[str, dict[str, float]]:
    """Named postures of the map file, each flattened to {joint: value}."""
    out: dict[str, dict[str, float]] = {}
    for name, doc in (yaml.safe_load(path.read_text()).get("stations") or {}).items():
        joints = {k: float(v) for k, v in (doc.get("joints") or {}).items()}
        for posture in (doc.get("arms") or {}).values():
            joints.update({k: float(v) for k, v in posture.items()})
        out[name] = joints
    return out


class Autonomy:
    """Everything the flight process does on its own between two operator commands."""

    def __init__(self, app: FlightApp, robot: RobotInterface, clock: Clock, run_dir: Path, run_id: str,
                 *, planner_wrapper: Any = None, on_mission_start: Any = None, tick_dt: float = 0.05,
                 warp: float | None = None, compute_scale: float = 1.0) -> None:
        self.app, self.robot, self.clock, self.run_dir = app, robot, clock, Path(run_dir)
        self.bus = TopicBus()
        dictionary = self.dictionary = load_dictionary(OPS / "objects.yaml")
        self.compute = ComputeMeter(compute_scale)
        perception = PerceptionChain(self.bus, robot, clock, dictionary, PERCEPTION, work=self.compute.measure)
        scene = PlanningScene(TemplateLibrary(), self.bus)
        xml = robot_mjcf()
        planner: Any = MotionPlanner(PlanningWorld(xml, load_map(OPS / "map.yaml"), scene), Kinematics(xml),
                                     hand_pose=_hand_pose)
        if planner_wrapper is not None:
            planner = planner_wrapper(planner)
        self.recorder = FlightRecorder(self.run_dir, run_id, mujoco.MjModel.from_xml_string(xml))
        self.services = Services(robot, clock, self.bus, scene, planner, perception, load_stations(),
                                 slots=load_slots(OPS / "map.yaml"), tick_dt=tick_dt, recorder=self.recorder)
        self._record_perception()
        self.engine: Engine | None = None
        self.reporter: StateReporter | None = None
        self.mode = ""  # "mission" or "step:<name>"
        self._on_mission_start = on_mission_start
        self._final_sent = False
        self._help_count = 0
        self._started_at: float | None = None  # on board, when the running block started
        self.waiting_s = 0.0  # of the running block: paused for the operator (help, e-stop, pause)
        self._wait_since: float | None = None
        self._estops = 0
        self._estop_request: str | None = None  # the e-stop's help request while it is not reset
        self._final_reason = ""
        # the scenario clock's idle rate (a restarted master may find the clock frozen mid-physics)
        self._warp = warp if isinstance(clock, SharedClock) and clock.master else None
        self.procedures = ProcedureLibrary(app.store, {BUILTIN_MISSION: MISSION_FILE})
        self._register()
        journal = self.run_dir / "taskforce.jsonl"
        if journal.exists():
            self._restore(journal)

    # ------------------------------------------------------------------ commands
    def _register(self) -> None:
        d = self.app.dispatcher
        d.register("remove-ctb", self._cmd_mission, args={"autonomy": str, "slot": str},
                   check=lambda a: self._check_idle(a) or self._check_slot(a))
        ProcedureCommands(self.procedures, self.app, self.clock, self._check_idle, self._run_mission).register()
        d.register("tree", self._cmd_tree)
        d.register("snapshot", self._cmd_snapshot, args={"camera": str},
                   check=lambda a: None if a.get("camera", "head_left") in self.robot.camera_names()
                   else f"no camera {a.get('camera')!r}")
        d.register("step", self._cmd_step, args={"name": str, "slot": str}, required=("name",),
                   check=lambda a: self._check_idle(a) or self._check_slot(a) or (
                       None if a["name"] in TELEOP_STEPS else f"no step {a['name']!r}; known: {', '.join(TELEOP_STEPS)}"))
        self.app.on_action = self._on_action

    def _check_idle(self, args: dict[str, Any]) -> str | None:
        if self.engine is not None and not self.engine.finished:
            return f"{self.mode or 'a block'} is still running (abort it first)"
        level = args.get("autonomy")
        if level is not None and level not in AUTONOMY_LEVELS:
            return f"autonomy must be one of {', '.join(AUTONOMY_LEVELS)}, not {level!r}"
        return None

    def _check_slot(self, args: dict[str, Any]) -> str | None:
        slot = args.get("slot", DEFAULT_SLOT)
        if slot not in self.services.slots:
            return f"no slot {slot!r} in the map; slots: {', '.join(sorted(self.services.slots))}"
        return None

    def _cmd_mission(self, command: Command, app: FlightApp) -> None:
        self._run_mission(BUILTIN_MISSION, {"slot": command.args.get("slot", DEFAULT_SLOT)},
                          command.args.get("autonomy", AutonomyLevel.HIGH.label))

    def _run_mission(self, name: str, params: dict[str, Any], autonomy: str) -> None:
        root = build(self.procedures.spec(name), name, self.procedures.registry, params)
        self._start(root, "mission", autonomy)
        with self.app.store.transaction():  # a restarted flight rebuilds the same mission
            self.app.store.put("mission.procedure", name)
            self.app.store.put("mission.params", params)
            self.app.store.put("mission.time", {"compute_s": 0.0, "waiting_s": 0.0})
        if self._on_mission_start is not None:
            self._on_mission_start(self.clock.now())

    def _cmd_step(self, command: Command, app: FlightApp) -> None:
        name = command.args["name"]
        type_name, params = TELEOP_STEPS[name]
        spec = BlockSpec(f"teleop_{name}", params=(Param("slot", str, DEFAULT_SLOT),)).add("step", type_name, **params)
        ok = "succeeded" if type_name.endswith("_step") else "done"
        spec.connect("self.start", "step.start").connect(f"step.{ok}", "self.succeeded").connect("step.failed", "self.failed")
        root = build(spec, name, REGISTRY, {"slot": command.args.get("slot", DEFAULT_SLOT)})
        self._start(root, f"step:{name}", AutonomyLevel.HIGH.label)
        if self._on_mission_start is not None:
            self._on_mission_start(self.clock.now())

    def _cmd_tree(self, command: Command, app: FlightApp) -> None:
        if self.engine is None:
            raise Rejected("unsupported", "nothing has run yet")
        app.send_down(snapshot_of(self.engine), PRIORITY_BULK)

    def _cmd_snapshot(self, command: Command, app: FlightApp) -> None:
        camera = command.args.get("camera", "head_left")
        app.send_down(Event("", "snapshot", self.clock.now(), {"camera": camera, "jpeg": self._jpeg(camera)}),
                      PRIORITY_BULK)

    def _jpeg(self, camera: str = "head_left") -> bytes | None:
        return self._snapshot(camera)[0]

    def _snapshot(self, camera: str = "head_left") -> tuple[bytes | None, CameraView | None]:
        """A JPEG of ``camera`` now and how it was taken (None, None from a blind camera)."""
        try:
            frame = self.robot.capture(camera)
        except Exception as exc:  # a blind camera must not stop a report
            log.warning("snapshot from %s failed: %s", camera, exc)
            return None, None
        jpeg = snapshot_jpeg(frame, SNAPSHOT_QUALITY)
        return jpeg, camera_view(frame, self.services.scene, self.dictionary) if jpeg else None

    # ------------------------------------------------------------------ operator actions
    def _on_action(self, action: OperatorAction, app: FlightApp) -> None:
        """Operator actions map onto the engine's controls; a refused one is answered with a rejection."""
        if self.engine is None:
            raise Rejected("unsupported", "no block is running")
        target = action.target or self.engine.root.path
        if self._estop_request is not None and action.action not in ESTOP_RESPONSES:
            raise Rejected("bad_args", f"the robot is e-stopped ({self._estop_request}): reset or abort first")
        if action.action == Action.RESET:
            self._reset(action)
            cmd: dict[str, Any] = {}
        elif action.action == Action.ADJUST:
            self._check_answerable(action, Action.ADJUST)
            self._adjust(action)
            cmd = {"op": "respond", "help_id": action.request, "response": Action.ADJUST.value,
                   "data": {"object": action.params.get("object")}} if action.request else {}
        elif action.action == Action.PLACE:
            self._check_answerable(action, Action.PLACE)
            self._place(action)
            cmd = {"op": "respond", "help_id": action.request, "response": Action.PLACE.value,
                   "data": {"object": action.params.get("object")}} if action.request else {}
        elif action.action == Action.AUTONOMY:
            cmd = {"op": "autonomy", "level": action.params.get("level")}
        elif action.action == Action.ABORT:
            # an abort ends the mission, whatever it answers: nothing half-done keeps running
            estop = self._end_estop()
            if action.request and action.request != estop:
                apply_operator(self.engine, {"op": "respond", "help_id": action.request, "response": Action.ABORT.value})
            cmd = {"op": "abort", "path": self.engine.root.path}
        elif action.request and action.action in (Action.RETRY, Action.SKIP):
            cmd = {"op": "respond", "help_id": action.request, "response": action.action}
        elif action.action == Action.RESUME and action.request:  # resuming what asked is retrying it
            cmd = {"op": "respond", "help_id": action.request, "response": Action.RETRY.value}
        else:
            cmd = {"op": action.action, "path": target}
        if cmd:
            result = apply_operator(self.engine, cmd)
            if not result["ok"]:
                raise Rejected("bad_args", result["error"])
        self.recorder.event(self.clock.now(), f"operator {action.action} {target}", data=dict(action.params))

    def _adjust(self, action: OperatorAction) -> None:
        p = action.params
        obj = p.get("object")
        if not isinstance(obj, str):
            raise Rejected("bad_args", "adjust needs params.object")
        try:
            values = [float(p.get(k, 0.0)) for k in ("dx", "dy", "dz", "droll", "dpitch", "dyaw")]
        except (TypeError, ValueError):
            raise Rejected("bad_args", "adjust offsets must be numbers") from None
        try:
            self.services.scene.set_offset(obj, values[:3], values[3:])
        except (OffsetRejected, KeyError) as exc:
            raise Rejected("bad_args", str(exc).strip("'\"")) from None

    def _place(self, action: OperatorAction) -> None:
        p = action.params
        obj = p.get("object")
        spec = self.dictionary.objects.get(obj) if isinstance(obj, str) else None
        if spec is None:
            known = ", ".join(sorted(self.dictionary.objects))
            raise Rejected("bad_args", f"place needs params.object, one of {known}")
        try:
            position = [float(v) for v in p.get("position")]
            rpy = [float(v) for v in p.get("rpy_deg", (0.0, 0.0, 0.0))]
        except (TypeError, ValueError):
            raise Rejected("bad_args",
                           "place needs params.position [x, y, z] (m, odom) and rpy_deg [3] (deg)") from None
        try:
            placed = self.services.scene.place(obj, spec.template, position, rpy, self.clock.now())
        except PlacementRejected as exc:
            raise Rejected("bad_args", str(exc)) from None
        self.recorder.template(obj, placed.pose, self._boxes(spec.template), placed.stamp)  # as perception's

    def _check_answerable(self, action: OperatorAction, response: str) -> None:
        """A correction that names a help request must be one it accepts: checked before the
        scene changes, so a refused answer leaves nothing half-applied."""
        if not action.request or self.engine is None:
            return
        try:
            self.engine.answerable(action.request, response)
        except OperatorError as exc:
            raise Rejected("bad_args", str(exc)) from None

    # ------------------------------------------------------------------ running
    def _start(self, root: Any, mode: str, autonomy: str) -> None:
        journal = self.run_dir / "taskforce.jsonl"
        journal.unlink(missing_ok=True)
        self._hold_clock()
        # a mission learns afresh; teleoperated steps of one task go on from what the last one learned
        carried = self.engine.memory if self.engine is not None and mode.startswith("step:") else None
        memory = carried if isinstance(carried, StepMemory) else StepMemory()
        self.engine = Engine(root, self.clock, journal=journal, autonomy=autonomy, services=self.services,
                             memory=memory)
        self._started_at = self.clock.now()
        self.waiting_s, self._wait_since = 0.0, None
        self.compute.restart()
        self._attach(mode)
        self.engine.start()

    def _restore(self, journal: Path) -> None:
        """After a crash: rebuild the mission from its journal and carry on (or ask, for an
        interrupted Task that is not safe to repeat)."""
        params = self.app.store.get("mission.params") or {}
        name = self.app.store.get("mission.procedure") or BUILTIN_MISSION
        spent = self.app.store.get("mission.time") or {}
        self.compute.total_s = float(spent.get("compute_s", 0.0))
        self.waiting_s = float(spent.get("waiting_s", 0.0))
        try:
            root = build(self.procedures.spec(name), name, self.procedures.registry, params)
        except (KeyError, DefinitionError) as exc:  # the procedure is gone or no longer builds
            log.error("cannot restore mission %s: %s", name, exc)
            self.engine = None
            return
        try:
            self.engine = Engine.restore(root, self.clock, journal, services=self.services, memory=StepMemory())
        except Exception as exc:  # a journal from another block, or unreadable: say so, start clean
            log.error("cannot restore from %s: %s", journal, exc)
            self.engine = None
            return
        self._attach("mission")
        self.app.send_down(Event(root.path, "restored", self.clock.now(),
                                 {"state": self.engine.root.state.name}), PRIORITY_REPORT)
        for req in self.engine.pending_help():  # raised while replaying, before the hooks were on
            self._on_help(req)
        fault = self.robot.fault_state()
        if fault.estop and not self.engine.finished:  # stopped while e-stopped: ask again
            self._estop(fault.faults)
        log.info("restored %s from %s: %s", root.path, journal, self.engine.root.state.name)

    def _attach(self, mode: str) -> None:
        assert self.engine is not None
        self.mode = mode
        self._final_sent = self.engine.finished
        self.reporter = StateReporter(self.engine, send=lambda b: self.app.endpoint.send(
            b, stream=PRIORITY_REPORT, priority=PRIORITY_REPORT), batch=True)
        self._batch_opened: float | None = None  # mission time of the oldest change not yet sent
        self.engine.on_help_request(self._on_help)
        self.engine.on_event(self._on_event)
        self.engine.on_state_change(self._on_state)

    def _flush(self, *, force: bool = False) -> None:
        """State changes go down batched: a batch opens with its first change and goes down
        REPORT_PERIOD_S later (at once before a help request or the final report). A step's end
        and the next step's start, a second or two apart, then share one small bundle, and an
        element that started and ended inside the window costs one change, not two."""
        if self.reporter is None or not self.reporter.pending:
            return
        now = self.clock.now()
        if self._batch_opened is None:
            self._batch_opened = now
        if force or now >= self._batch_opened + REPORT_PERIOD_S:
            self.reporter.flush()
            self._batch_opened = None
            # what the robot computed and waited goes on after a restart (kept as reports go down)
            self.app.store.put("mission.time", {"compute_s": self.compute.total_s, "waiting_s": self.waiting_s})

    def _on_help(self, req: TaskHelp) -> None:
        self._ask(req.id, req.element, req.reason, req.context, list(req.responses))

    def _ask(self, help_id: str, element: str, reason: str, context: dict[str, Any], responses: list[str]) -> None:
        """One help request down, with a snapshot, after the state changes that led to it."""
        self._flush(force=True)
        self._help_count += 1
        now, small = self.clock.now(), _small(context)
        jpeg, view = self._snapshot()
        self.app.send_down(HelpRequest(help_id, element, reason, small, responses, jpeg, now, view), PRIORITY_CONTROL)
        self.recorder.help_request(now, f"help {help_id} {element}: {reason}", small)

    def _on_event(self, ev: Any) -> None:
        """Failures (with their reasons) go down as events; the states travel as StateReports."""
        if ev.name in ("failed", "timeout") or ev.name in ("recover", "replan", "retry"):
            data = {k: ev.payload[k] for k in ("reason", "detail", "attempt") if k in ev.payload}
            if "detail" in data:
                data["detail"] = str(data["detail"])[:120]
            self.app.send_down(Event(ev.source, ev.name, ev.t, data), PRIORITY_REPORT)
        self.recorder.event(ev.t, f"{ev.source}.{ev.name}", data=_small(ev.payload))

    def _on_state(self, el: Any, state: Any, t: float) -> None:
        """The block graph in the recording, redrawn when a step of the mission changes state."""
        if self.engine is not None and (el.parent is None or el.parent is self.engine.root):
            self.recorder.block_graph(t, graph(self.engine))

    def busy(self) -> bool:
        return self.engine is not None and self.engine.busy()

    def tick(self) -> bool:
        """One engine tick and ``tick_dt`` of robot time if anything runs; False when idle."""
        engine = self.engine
        if engine is None or not engine.busy() or self._estop_request is not None:
            if engine is not None and engine.finished:
                self._final()  # an operator's abort ends a block between ticks
            elif engine is not None:
                self._waiting()
            self._flush(force=True)
            self._idle()
            return False
        fault = self.robot.fault_state()
        if fault.estop and not engine.finished:
            self._estop(fault.faults)
            return False
        self._hold_clock()
        self._waited()
        with self.compute.measure():
            engine.tick()
        # the world goes on while the robot thinks: its computing is mission time too
        self.robot.advance(self.services.tick_dt + self.compute.take_owed())
        self.services.perception.poll()
        state = self.robot.joint_state()
        self.recorder.robot_state(state, wrench=self.robot.wrist_wrench)
        if engine.finished:
            self._final()
        self._flush()
        return True

    def _estop(self, reasons: tuple[str, ...]) -> None:
        """A software e-stop: nothing may keep moving. The block pauses where it is (a cut
        motion is planned again from where the arm stopped once it resumes) and the operator is
        asked to clear the faults and reset, or to abort."""
        engine = self.engine
        assert engine is not None
        self.robot.stop()
        now = self.clock.now()
        log.error("e-stop during %s: %s", self.mode, reasons)
        cut = [el.path for el in engine.root.walk() if isinstance(el, Task) and el.state is ElementState.RUNNING]
        self.app.send_down(Event(engine.root.path, "estop", now, {"faults": list(reasons)}), PRIORITY_CONTROL)
        if engine.root.state is ElementState.RUNNING:
            engine.pause(engine.root.path)
        self._estops += 1
        self._estop_request = f"estop{self._estops}"
        context = {"faults": list(reasons), "interrupted": cut,
                   "tried": "software e-stop: the arms hold where they stopped; clear the faults and "
                            "reset to continue (interrupted motions are planned again), or abort"}
        self._ask(self._estop_request, cut[-1] if cut else engine.root.path, "estop", context, list(ESTOP_RESPONSES))

    def _reset(self, action: OperatorAction) -> None:
        """The operator's answer to an e-stop: clear the faults, then the paused block goes on.
        A fault whose cause persists refuses the reset; the request stays open."""
        engine, pending = self.engine, self._estop_request
        if pending is None or engine is None:
            raise Rejected("bad_args", "no e-stop to reset")
        if action.request not in ("", pending):
            raise Rejected("bad_args", f"{action.request} is not the pending e-stop ({pending})")
        try:
            self.robot.reset()
        except RobotFault as exc:
            raise Rejected("failed", str(exc)) from None
        self._estop_request = None
        if engine.root.state is ElementState.PAUSED:
            engine.resume(engine.root.path)
        self.app.send_down(Event(engine.root.path, "estop_cleared", self.clock.now(), {}), PRIORITY_CONTROL)

    def _end_estop(self) -> str | None:
        """An abort answers a pending e-stop too (the mission ends saying why it stopped);
        returns that e-stop's request id, if there was one."""
        pending, self._estop_request = self._estop_request, None
        if pending is not None:
            self._final_reason = f"estop ({pending}), then aborted by the operator"
        return pending

    def _final(self) -> None:
        if self._final_sent or self.engine is None:
            return
        self._final_sent = True
        reason = self._final_reason
        self._waited()
        self._flush(force=True)
        outcome = self.engine.outcome or ("aborted" if self.engine.root.state.name == "ABORTED" else "failed")
        figures = {"mode": self.mode, "help_requests": self._help_count, **self.services.counters,
                   "compute_s": round(self.compute.total_s, 3), "waiting_s": round(self.waiting_s, 3)}
        if reason:
            figures["reason"] = reason
        if self.mode.startswith("step:"):
            step = self.mode.split(":", 1)[1]
            self.app.send_down(Event(self.engine.root.path, "step_done", self.clock.now(),
                                     {"step": step, "outcome": outcome, "reason": reason,
                                      "started": self._started_at}), PRIORITY_REPORT)
            self._cmd_snapshot(Command("snapshot", {}), self.app)
        else:
            self.app.send_down(FinalReport(outcome, self.clock.now(), figures), PRIORITY_CONTROL)
        log.info("%s ended: %s %s", self.mode, outcome, figures)

    def _waiting(self) -> None:
        """The block is paused or an e-stop awaits its reset: the robot waits for the operator."""
        if self._wait_since is None:
            self._wait_since = self.clock.now()

    def _waited(self) -> None:
        """The robot works again: the wait since :meth:`_waiting` is over."""
        if self._wait_since is not None:
            self.waiting_s += max(0.0, self.clock.now() - self._wait_since)
            self._wait_since = None

    def _hold_clock(self) -> None:
        """Work under way: the scenario clock stops warping at once (planning before the first
        motion must not count x the warp rate); from here it moves with the physics."""
        warping = self._warp is not None and self._warp != WORK_RATE and self.clock.rate == self._warp  # type: ignore[union-attr]
        if warping:
            self.clock.set_rate(WORK_RATE)  # type: ignore[union-attr]

    def _idle(self) -> None:
        """Nothing runs: let the scenario clock warp again (the robot holds still)."""
        if self._warp is not None and self.clock.rate != self._warp:  # type: ignore[union-attr]
            self.clock.set_rate(self._warp)  # type: ignore[union-attr]

    def _record_perception(self) -> None:
        rec, bus = self.recorder, self.bus
        bus.subscribe("camera/*", rec.camera)
        bus.subscribe(MARKERS_TOPIC, lambda m: rec.markers(m.stamp, m.detections))
        bus.subscribe("object_pose/*", lambda m: rec.object_pose(m.object, m.pose, m.stamp))
        bus.subscribe(SCENE_UPSERT, lambda m: rec.template(m.object, m.pose, self._boxes(m.template), m.stamp))
        bus.subscribe(SCENE_REMOVE, lambda name: rec.template_removed(name, self.clock.now()))

    def _boxes(self, template: str) -> list[tuple[np.ndarray, Pose]]:
        """A template's collision boxes (half sizes, pose in the object frame) for the recording."""
        library = self.services.scene.library
        if template not in library:
            return []
        return [(np.asarray(s.size, dtype=float), s.pose) for s in library.get(template).collision if s.kind == "box"]

    def close(self) -> None:
        if self.engine is not None and self.engine.journal is not None:
            self.engine.journal.sync()
        self.recorder.close()


def _hand_pose(side: str, preset: HandPreset) -> dict[str, float]:
    """The hand's joint angles for a preset: the planner checks each segment with the hand
    shaped as the waypoint commands (the robot's own hand table, not the world)."""
    return preset_targets(preset, HAND_JOINTS[side])


def _small(data: dict[str, Any], limit: int = 600) -> dict[str, Any]:
    """Context for the downlink, with long values cut (help requests must stay compact)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        text = repr(value)
        out[key] = value if len(text) <= limit else text[:limit] + "..."
    return out
