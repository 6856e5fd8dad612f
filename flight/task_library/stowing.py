"""Stowing a held bag in a slot: carrying it there by where the hand holds it, checking that the
hand let it go, and checking by looking that it sits in the slot's bay and stays there.

The slot's frame comes from the map (structure, where the bay is), carried by its rack's labels
where the robot located them (:mod:`flight.task_library.rack_frames`); where the base stands is
found from where the robot's own kinematics put its hand, so the bag, not the base, lands at
the place asked for. The seated check reads only perception's filtered poses of the bag, the
released check only the wrist and the finger servos: no simulator truth."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flight.geometry import rotation_of, tilt_deg
from flight.perception.messages import ObjectPose
from flight.robot.interface import Pose
from flight.robot.joints import CARRIAGE_JOINTS
from flight.task_library.affordance import PlanHandLine
from flight.task_library.holding import SIDES, WristWindow, hand_reading, hooking_fingers
from flight.task_library.rack_frames import slot_frame
from flight.task_library.standing import PullNearObject, heading_of
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["CarryToSlot", "CheckDepth", "across_slot", "PlanHandOverSlot", "VerifyReleased", "VerifySeated", "base_for_hand", "in_slot_frame", "seated_errors"]


def base_for_hand(slot: Pose, hand_at: Sequence[float], base: Sequence[float], hand: Sequence[float],
                  dyaw_deg: float = 180.0) -> dict[str, float]:
    """Carriage joint targets (odom x, y, yaw) that bring the hand, held as it is now relative to
    the base (``base``: the carriage's x, y, yaw now; ``hand``: the palm's odom x, y now), to
    ``hand_at`` = [x, y] in the slot's floor frame, the base turned ``dyaw_deg`` from the slot's
    heading (180: facing the rack)."""
    bx, by, byaw = (float(v) for v in base)
    c, s = math.cos(byaw), math.sin(byaw)
    dx, dy = float(hand[0]) - bx, float(hand[1]) - by
    local = (c * dx + s * dy, -s * dx + c * dy)  # the palm in the carriage's frame
    psi = heading_of(slot)
    cs, ss = math.cos(psi), math.sin(psi)
    tx = float(slot.position[0]) + cs * float(hand_at[0]) - ss * float(hand_at[1])
    ty = float(slot.position[1]) + ss * float(hand_at[0]) + cs * float(hand_at[1])
    yaw = math.remainder(psi + math.radians(dyaw_deg), 2 * math.pi)
    c2, s2 = math.cos(yaw), math.sin(yaw)
    x_name, y_name, _, yaw_name = CARRIAGE_JOINTS
    return {x_name: tx - (c2 * local[0] - s2 * local[1]), y_name: ty - (s2 * local[0] + c2 * local[1]), yaw_name: yaw}


def across_slot(slot: Pose, point: Sequence[float]) -> float:
    """How far ``point`` (odom) lies across the slot: its y in the slot's frame."""
    return float(rotation_of(slot).inv().apply(np.asarray(point, dtype=float) - np.asarray(slot.position, dtype=float))[1])


def in_slot_frame(slot: Pose, pose: Pose) -> tuple[np.ndarray, float, float]:
    """``pose`` (odom) in the slot's frame: its position, its heading against the slot's (deg) and
    its tilt off the floor plane (deg: the angle of its up axis from the vertical)."""
    position = rotation_of(slot).inv().apply(np.asarray(pose.position, float) - np.asarray(slot.position, float))
    tilt = tilt_deg(pose.quaternion)
    x_axis = rotation_of(pose).apply([1.0, 0.0, 0.0])
    turn = math.remainder(math.atan2(float(x_axis[1]), float(x_axis[0])) - heading_of(slot), 2 * math.pi)
    return position, math.degrees(turn), tilt


def seated_errors(slot: Pose, poses: Sequence[Pose], *, depth_m: Sequence[float], max_sideways_m: float,
                  height_m: Sequence[float], max_turn_deg: float, max_tilt_deg: float,
                  max_drift_m: float) -> tuple[dict[str, float], list[str]]:
    """How a bag seen at ``poses`` (in time order) sits in the slot: the figures of the median
    estimate in the slot's frame, and what is out of tolerance (empty: seated and still). Depth
    counts into the bay (the slot frame's -x); drift is how far the last third of the estimates
    lies from the first third (a bag sliding off the shelf after the hand let go)."""
    positions = np.array([in_slot_frame(slot, p)[0] for p in poses], dtype=float)
    middle = np.median(positions, axis=0)
    _, turn, tilt = in_slot_frame(slot, poses[-1])
    third = max(1, len(poses) // 3)
    drift = float(np.linalg.norm(np.median(positions[-third:], axis=0) - np.median(positions[:third], axis=0)))
    figures = {"depth_m": round(-float(middle[0]), 4), "sideways_m": round(float(middle[1]), 4),
               "height_m": round(float(middle[2]), 4), "turn_deg": round(turn, 1), "tilt_deg": round(tilt, 1),
               "drift_mm": round(drift * 1000, 1), "sightings": len(poses)}
    errors = []
    if not depth_m[0] <= figures["depth_m"] <= depth_m[1]:
        errors.append(f"its centre is {figures['depth_m']:.3f} m into the bay (needs {depth_m[0]:g}..{depth_m[1]:g})")
    if abs(figures["sideways_m"]) > max_sideways_m:
        errors.append(f"it is {figures['sideways_m']:+.3f} m off the bay's middle (max {max_sideways_m:g})")
    if not height_m[0] <= figures["height_m"] <= height_m[1]:
        errors.append(f"its frame is {figures['height_m']:.3f} m over the shelf (needs {height_m[0]:g}..{height_m[1]:g}: "
                      f"resting on it)")
    if abs(turn) > max_turn_deg:
        errors.append(f"it is turned {turn:+.1f} deg from the slot (max {max_turn_deg:g})")
    if tilt > max_tilt_deg:
        errors.append(f"it is tilted {tilt:.1f} deg (max {max_tilt_deg:g}: not flat on the shelf)")
    if drift > max_drift_m:
        errors.append(f"it moved {drift * 1000:.0f} mm while the robot looked (max {max_drift_m * 1000:.0f}): not retained")
    return figures, errors


@register_task("carry_to_slot")
class CarryToSlot(PullNearObject):
    """Moves the base, the arm held, so that the ``side`` hand (and what it holds) lands at
    ``hand_at`` in the frame of the map's slot ``slot``, the base facing the rack; watched on the
    wrist force as a pull is (the template's waypoint bounds it: a bag caught on the shelf's edge
    stops the move)."""

    params = tuple(p for p in PullNearObject.params if p.name != "stand_off") + (
        Param("hand_at", list, required=True, length=2, doc="[x, y]: where the palm goes in the slot's floor frame (+x out of the bay)"),
        Param("facing_deg", float, 180.0, (-360.0, 360.0), doc="the base's heading from the slot's (180: facing the rack)"),
        Param("side", str, "right", choices=SIDES),
        Param("keep_sideways", bool, False, doc="the palm keeps its place across the slot (hand_at's y is not used) "
              "and the base its heading (facing_deg is not used): a push along the bay at the bag's middle, "
              "wherever it lies, the finger not swung across the face as a base turning about its centre would"),
    )

    def goal_joints(self) -> dict[str, float] | None:
        station = self.services.stations.get(self.p["station"])
        if station is None:
            self.finish("failed", reason="bad_station", detail=f"no station {self.p['station']!r} "
                        f"(known: {', '.join(sorted(self.services.stations))})")
            return None
        slot, _ = slot_frame(self, self.p["slot"])
        at = self.p["hand_at"]
        if slot is None:
            self.finish("failed", reason="bad_params", detail=f"slot must be a slot of the map "
                        f"({', '.join(sorted(self.services.slots))}), got {self.p['slot']!r}")
            return None
        state = self.services.robot.joint_state()
        x_name, y_name, _, yaw_name = CARRIAGE_JOINTS  # the carriage stands at the station's height
        base = [state.get(x_name), state.get(y_name), state.get(yaw_name)]
        hand = self.services.planner.site_pose(self.p["side"], state).position
        facing = self.p["facing_deg"]
        if self.p["keep_sideways"]:
            at = [at[0], across_slot(slot, hand)]
            facing = math.degrees(base[2] - heading_of(slot))
        goal = base_for_hand(slot, at, base, hand, facing)
        move = math.hypot(goal[x_name] - base[0], goal[y_name] - base[1])
        if move > self.p["max_move_m"]:
            self.finish("failed", reason="no_standing_place",
                        detail=f"the place that puts the hand at {at} of {self.p['slot']} is {move:.2f} m away "
                               f"(> {self.p['max_move_m']:g} m)")
            return None
        return {**station, **goal}


@register_task("plan_hand_over_slot")
class PlanHandOverSlot(PlanHandLine):
    """A straight vertical line of the closed hand to ``height_m`` over the shelf of slot
    ``slot`` (the map's): where a held bag's lowest corner clears the shelf's edge, or where it
    lands on the shelf, whatever height the carry left the hand at."""

    params = tuple(p for p in PlanHandLine.params if p.name != "offset") + (
        Param("slot", str, required=True, doc="a slot of the map"),
        Param("height_m", float, required=True, range=(0.0, 0.8), doc="the palm over the slot's shelf (m)"),
    )

    def update(self) -> str | None:
        slot, why = slot_frame(self, self.p["slot"])
        if slot is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        palm = self.services.planner.site_pose(self.p["side"], self.services.robot.joint_state()).position
        self.p["offset"] = [0.0, 0.0, float(slot.position[2]) + self.p["height_m"] - float(palm[2])]
        return super().update()


@register_task("verify_released")
class VerifyReleased(Task):
    """Checks that a hand has let go: none of its hooking fingers strains on anything and the
    wrist carries less than ``max_weight_n`` over its tare (a bag still hooked hangs on it)."""

    outcomes = ("done", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("fingers", list, ["index", "middle", "ring", "little"]),
        Param("max_strain_nm", float, 0.1, (0.01, 10.0), doc="a finger straining this much still holds"),
        Param("max_weight_n", float, 8.0, (0.5, 500.0), doc="the lightest bag's weight, less margin"),
        Param("settle_s", float, 0.5, (0.0, 10.0)),
        Param("window_s", float, 0.5, (0.05, 10.0)),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        fingers = hooking_fingers(self)
        if fingers is not None:
            self._fingers = fingers
            self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])
        return None

    def update(self) -> str | None:
        if not self._window.sample():
            return None
        strain, weight, tare = hand_reading(self, self._fingers, self._window)
        on = [f for f, nm in strain.items() if nm >= self.p["max_strain_nm"]]
        figures = {"weight_n": round(weight, 1), "fingers_on": on, "tare": "wrist" if tare is not None else "model"}
        problems = []
        if on:
            problems.append(f"fingers {on} still strain on something")
        if weight >= self.p["max_weight_n"]:
            problems.append(f"the wrist still carries {weight:.1f} N over its tare (max {self.p['max_weight_n']:g} N)")
        if problems:
            self.finish("failed", reason="still_held", detail="the hand has not let go: " + "; ".join(problems), **figures)
        else:
            self.finish("done", **figures)
        return None


@register_task("verify_seated")
class VerifySeated(Task):
    """Checks by looking that ``object`` sits in slot ``slot``'s bay and stays there: its filtered
    poses from perception, taken ``settle_s`` after the start for ``observe_s``, lie inside the
    bay within the tolerances, flat on the shelf, facing out, and do not drift (the slot's own
    retention: a bag that slides after the hand let go is not stowed)."""

    outcomes = ("done", "failed")
    params = (
        Param("slot", str, required=True, doc="a slot of the map"),
        Param("object", str, "ctb"),
        Param("settle_s", float, 1.0, (0.0, 30.0)),
        Param("observe_s", float, 3.0, (0.5, 60.0)),
        Param("min_sightings", int, 3, (1, 1000)),
        Param("depth_m", list, [0.15, 0.75], length=2, range=(0.0, 1.5), doc="[min, max]: the centre this far into the bay (m): its front "
              "inside the bay's front, its back at most at the back panel (0.84 m in), with the estimate's error"),
        Param("max_sideways_m", float, 0.12, (0.0, 0.4)),
        Param("height_m", list, [0.0, 0.25], length=2, range=(-0.5, 1.0), doc="[min, max]: the template frame over the shelf (m)"),
        Param("max_turn_deg", float, 20.0, (0.0, 90.0), doc="as far as a bay holds bags turned (the world's)"),
        Param("max_tilt_deg", float, 5.0, (0.0, 90.0)),
        Param("max_drift_m", float, 0.01, (0.001, 0.2)),
    )

    def setup(self) -> None:
        self._poses: list[ObjectPose] = []
        self._since = math.inf
        self.services.bus.subscribe(f"object_pose/{self.p['object']}", self._on_pose)

    def _on_pose(self, msg: ObjectPose) -> None:
        if msg.stamp >= self._since + self.p["settle_s"]:
            self._poses.append(msg)

    def on_start(self, event: ElementEvent) -> str | None:
        self._slot, why = slot_frame(self, self.p["slot"])
        if self._slot is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        self._since, self._poses = self.now, []
        return None

    def update(self) -> str | None:
        if self.now - self._since < self.p["settle_s"] + self.p["observe_s"]:
            return None
        if len(self._poses) < self.p["min_sightings"]:
            self.finish("failed", reason="not_seen", detail=f"{self.p['object']} seen {len(self._poses)} times in "
                        f"{self.p['observe_s']:g} s (needs {self.p['min_sightings']})", sightings=len(self._poses))
            return None
        figures, errors = self._judged()
        if errors:
            self.finish("failed", reason="not_seated", detail=f"{self.p['object']} is not seated in {self.p['slot']}: "
                        + "; ".join(errors), **figures)
        else:
            self.finish("done", **figures)
        return None

    def _judged(self) -> tuple[dict[str, float], list[str]]:
        """The poses seen, judged against the params' tolerances (:func:`seated_errors`)."""
        return seated_errors(
            self._slot, [p.pose for p in self._poses], depth_m=self.p["depth_m"], max_sideways_m=self.p["max_sideways_m"],
            height_m=self.p["height_m"], max_turn_deg=self.p["max_turn_deg"], max_tilt_deg=self.p["max_tilt_deg"],
            max_drift_m=self.p["max_drift_m"])


@register_task("check_depth")
class CheckDepth(VerifySeated):
    """Looks how deep ``object`` lies in slot ``slot``'s bay, as :class:`VerifySeated` looks:
    ``shallow`` when it lies flat and square on the shelf but its centre is less than
    ``depth_m``'s minimum into the bay (let go near the bay's front: a push along the bay seats
    it), ``unseen`` when it was not seen ``min_sightings`` times (a half CTB low in its bay has its
    markers at the edge of the view: looked at from farther back), else ``deep`` (the seated
    check after it judges the rest)."""

    outcomes = ("deep", "shallow", "unseen", "failed")

    def update(self) -> str | None:
        if self.now - self._since < self.p["settle_s"] + self.p["observe_s"]:
            return None
        if len(self._poses) < self.p["min_sightings"]:
            self.finish("unseen", sightings=len(self._poses))
            return None
        figures, _ = self._judged()
        flat = (figures["tilt_deg"] <= self.p["max_tilt_deg"] and abs(figures["turn_deg"]) <= self.p["max_turn_deg"]
                and figures["drift_mm"] <= self.p["max_drift_m"] * 1000)
        self.finish("shallow" if flat and figures["depth_m"] < self.p["depth_m"][0] else "deep", **figures)
        return None
