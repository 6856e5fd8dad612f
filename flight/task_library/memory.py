"""The mission's step memory: what a step learned that a later step uses, owned by the TaskForce
engine and journaled with its Block, so a flight process killed mid-mission finds it again.

Per step (the name a step's Tasks share in their ``step`` parameter, e.g. ``grasp``):

* ``estimates`` -- the object poses the step's latest plan was made with (a tactile search
  centres on them);
* ``reference`` -- the object poses of its first plan since its block began: what a check
  compares with, and what the pull and the carry stand by (a bag being pulled moves with the
  hand). A replan after an interrupted or partly done action does not move it;
* ``plan`` -- its latest plan, from ``plan_step`` to ``execute_step``. It lives in this process
  only and is never journaled: after a restart the arm is not where that plan starts, so the
  step plans again from where the arm is, with what perception sees then;
* ``contact_paths`` -- the joint paths of that plan's contact (Cartesian) segments, journaled:
  the one thing of a plan a restarted flight uses, and only backwards (a press cut by a crash
  leaves the finger on the housing, where no plan may start: it backs out the way it came,
  which was free when it was planned and which the arm has just travelled).

Per rack: where the robot saw it (``located``: its labels' pose, from which its slots' frames
follow, :mod:`flight.task_library.rack_frames`).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flight.planning.motion import Plan
from flight.robot.interface import HandPreset, Pose, Side
from flight.taskforce.memory import Change, JournaledMemory

__all__ = ["ContactPath", "Reference", "StepRecord", "StepMemory", "Weighing", "memory_of"]

PATH_DECIMALS = 6  # rad: a journaled path point to a micro-radian


@dataclass
class Reference:
    """A step's object poses as it first planned since its block began (``began``)."""

    began: float | None
    poses: dict[str, Pose]


@dataclass(frozen=True)
class ContactPath:
    """One contact segment of a step's plan: the waypoint it reaches, what the hand does, and the
    arm's joint path to it."""

    waypoint: str
    side: Side
    hand: HandPreset  # during the motion
    on_arrival: HandPreset | None  # commanded when it arrives (a grasp closing)
    touch_pads: tuple[str, ...]  # what the executor feels on arrival ...
    touch_min: float  # ... at least this (N, summed; 0: nothing expected)
    joints: tuple[str, ...]
    path: np.ndarray  # (points, joints)

    def to_dict(self) -> dict[str, Any]:
        return {"waypoint": self.waypoint, "side": self.side, "hand": self.hand.value,
                "on_arrival": self.on_arrival.value if self.on_arrival is not None else None,
                "touch_pads": list(self.touch_pads), "touch_min": self.touch_min, "joints": list(self.joints),
                "path": np.round(self.path, PATH_DECIMALS).tolist()}

    @staticmethod
    def from_dict(data: Any) -> ContactPath:
        try:
            joints = tuple(str(j) for j in data["joints"])
            path = np.array(data["path"], dtype=float)
            if path.ndim != 2 or path.shape[1] != len(joints) or len(path) < 2:
                raise ValueError(f"a path of {len(joints)} joints, got shape {path.shape}")
            on_arrival = data["on_arrival"]
            return ContactPath(str(data["waypoint"]), data["side"], HandPreset(data["hand"]),
                               None if on_arrival is None else HandPreset(on_arrival),
                               tuple(str(p) for p in data["touch_pads"]), float(data["touch_min"]), joints, path)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"step memory contact path: {exc}") from None


@dataclass(frozen=True)
class Weighing:
    """What a heft found: the bag's weight (N; None when the hand alone bore more than one arm
    may carry before the bag's front left the shelf, and the heft stopped) and that load."""

    weight_n: float | None
    load_n: float


@dataclass
class StepRecord:
    estimates: dict[str, Pose] = field(default_factory=dict)
    reference: Reference | None = None
    plan: Plan | None = None
    contact_paths: list[ContactPath] = field(default_factory=list)


class StepMemory(JournaledMemory):
    """What the steps of a mission learned, by step name; every change journaled by its engine."""

    def __init__(self) -> None:
        super().__init__()
        self._steps: dict[str, StepRecord] = {}
        self._findings: dict[str, dict[str, Any]] = {}
        self._racks: dict[str, Pose] = {}
        self._weighings: dict[str, Weighing] = {}

    # ---- what the Tasks record
    def planned(self, step: str, plan: Plan, estimates: dict[str, Pose], began: float | None) -> None:
        """``step`` planned ``plan`` with the objects at ``estimates``; its block began at
        ``began``: the first plan since then is also the step's reference. A failed plan leaves
        the contact paths of the plan before it: the arm is still where that one's motion left
        it, and backing off (a restart, ``back_off_step``) goes along them."""
        self._record(step).plan = plan
        change: Change = {"step": step, "estimates": {name: _pose_out(p) for name, p in estimates.items()}}
        if plan.ok:
            change["contact_paths"] = [c.to_dict() for c in _contact_paths(plan)]
        ref = self._record(step).reference
        if ref is None or ref.began != began:
            change["began"] = began
        self.changed(change)

    def found(self, slot: str, row: dict[str, Any]) -> None:
        """What an inspection of ``slot`` found (plain data: it goes down in the final report)."""
        self.changed({"finding": slot, "row": dict(row)})

    def located(self, rack: str, pose: Pose) -> None:
        """The robot saw ``rack``'s labels at ``pose`` (odom)."""
        self.changed({"rack": rack, "pose": _pose_out(pose)})

    def weighed(self, object: str, weighing: Weighing) -> None:
        """A heft of ``object`` in its bay weighed it (what decides how it may be carried)."""
        self.changed({"weighed": object, "weight_n": weighing.weight_n, "load_n": weighing.load_n})

    # ---- what the Tasks read
    def rack_pose(self, rack: str) -> Pose | None:
        """Where the robot last saw ``rack``'s labels (None: not seen this mission)."""
        return self._racks.get(rack)

    def weighing(self, object: str) -> Weighing | None:
        """The last heft's weighing of ``object`` this mission (None: not weighed)."""
        return self._weighings.get(object)

    def findings(self) -> dict[str, dict[str, Any]]:
        """Every slot inspected, in the order they were, with what was found there."""
        return {slot: dict(row) for slot, row in self._findings.items()}

    def plan(self, step: str) -> Plan | None:
        rec = self._steps.get(step)
        return rec.plan if rec is not None else None

    def estimates(self, step: str) -> dict[str, Pose]:
        rec = self._steps.get(step)
        return dict(rec.estimates) if rec is not None else {}

    def reference(self, step: str) -> dict[str, Pose]:
        rec = self._steps.get(step)
        return dict(rec.reference.poses) if rec is not None and rec.reference is not None else {}

    def reference_began(self, step: str) -> float | None:
        """When the block whose first plan is ``step``'s reference began (None: no reference,
        or a block with no start time)."""
        rec = self._steps.get(step)
        return rec.reference.began if rec is not None and rec.reference is not None else None

    def contact_paths(self, step: str) -> list[ContactPath]:
        rec = self._steps.get(step)
        return list(rec.contact_paths) if rec is not None else []

    def planned_since(self, step: str, began: float | None) -> bool:
        """Whether ``step`` planned already in its block's run that began at ``began``."""
        rec = self._steps.get(step)
        return rec is not None and rec.reference is not None and rec.reference.began == began

    def steps(self) -> list[str]:
        return list(self._steps)

    # ---- journal
    def apply(self, change: Change) -> None:
        if "rack" in change:
            self._racks[_str(change, "rack")] = _pose_in(change.get("pose"), str(change["rack"]))
            return
        if "weighed" in change:
            try:
                weight = change["weight_n"]
                self._weighings[_str(change, "weighed")] = Weighing(None if weight is None else float(weight),
                                                                    float(change["load_n"]))
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"step memory weighing of {change['weighed']!r}: {exc}") from None
            return
        if "finding" in change:
            row = change.get("row")
            if not isinstance(row, dict):
                raise ValueError(f"step memory finding of {change['finding']!r} has no row mapping")
            self._findings[_str(change, "finding")] = dict(row)
            return
        rec = self._record(_str(change, "step"))
        poses = change.get("estimates")
        if not isinstance(poses, dict):
            raise ValueError(f"step memory change of {change['step']!r} has no estimates mapping")
        rec.estimates = {str(name): _pose_in(p, name) for name, p in poses.items()}
        if "contact_paths" in change:
            rec.contact_paths = [ContactPath.from_dict(c) for c in change["contact_paths"]]
        if "began" in change:
            began = change["began"]
            rec.reference = Reference(None if began is None else float(began), dict(rec.estimates))

    def snapshot(self) -> Iterator[Change]:
        for rack, pose in self._racks.items():
            yield {"rack": rack, "pose": _pose_out(pose)}
        for slot, row in self._findings.items():
            yield {"finding": slot, "row": dict(row)}
        for object, w in self._weighings.items():
            yield {"weighed": object, "weight_n": w.weight_n, "load_n": w.load_n}
        for step, rec in self._steps.items():
            if rec.reference is not None:
                yield {"step": step, "estimates": {n: _pose_out(p) for n, p in rec.reference.poses.items()},
                       "began": rec.reference.began}
            if rec.estimates:
                yield {"step": step, "estimates": {n: _pose_out(p) for n, p in rec.estimates.items()},
                       "contact_paths": [c.to_dict() for c in rec.contact_paths]}

    def _record(self, step: str) -> StepRecord:
        return self._steps.setdefault(step, StepRecord())


def memory_of(task: Any) -> StepMemory:
    """The step memory of the engine running ``task`` (the flight wiring gives every engine one)."""
    memory = task.step_memory
    if not isinstance(memory, StepMemory):
        raise RuntimeError(f"{task.path}: its engine has no step memory (give Engine(memory=StepMemory()))")
    return memory


def _contact_paths(plan: Plan) -> list[ContactPath]:
    out = []
    for seg in plan.segments:
        wp = seg.waypoint
        if wp.cartesian:
            touch = wp.touch
            out.append(ContactPath(wp.name, wp.side, wp.hand, wp.on_arrival, touch.pads if touch else (),
                                   float(touch.min) if touch else 0.0, tuple(seg.trajectory.joint_names),
                                   np.asarray(seg.trajectory.positions, dtype=float)))
    return out


def _pose_out(pose: Pose) -> dict[str, list[float]]:
    """A pose as journal data, at full precision (a restored reference is the one planned with)."""
    return {"position": [float(v) for v in pose.position], "quaternion": [float(v) for v in pose.quaternion]}


def _pose_in(data: Any, name: str) -> Pose:
    try:
        position = np.array(data["position"], dtype=float)
        quaternion = np.array(data["quaternion"], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"step memory pose of {name!r} needs position [3] and quaternion [4], got {data!r}") from None
    if position.shape != (3,) or quaternion.shape != (4,):
        raise ValueError(f"step memory pose of {name!r} needs position [3] and quaternion [4], got {data!r}")
    return Pose(position, quaternion)


def _str(change: Change, key: str) -> str:
    value = change.get(key)
    if not isinstance(value, str):
        raise ValueError(f"step memory change needs a string {key!r}, got {value!r}")
    return value
