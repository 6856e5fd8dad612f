"""Standing places found from what the robot sees: the base posed relative to an object.

Where the robot stands to work on a bag, and where it backs off to when it pulls the bag out
and carries it clear, are fixed relations to the bag's template (its pose as perception
placed it, or as a step planned with it), never fixed points in the map: a bag shifted,
turned or in another slot moves the standing places with it, up to the upper shelf (the
carriage lifts the robot until the object is within its arms' working height). The map only
says where the rack's bays are, so the robot knows where to look first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from flight.control.checks import force_magnitude
from flight.geometry import pose_from, rotation_of
from flight.robot.description import CARRIAGE_Z_RANGE
from flight.robot.interface import Pose, Side
from flight.robot.joints import CARRIAGE_JOINTS
from flight.task_library.memory import memory_of
from flight.task_library.rack_frames import slot_frame
from flight.task_library.motion import MoveToStation
from flight.taskforce import ElementEvent, Param, register_task

__all__ = ["FORCE_DEBOUNCE_S", "MoveNearObject", "PullNearObject", "base_pose_near", "heading_of", "standing_height",
           "turned_to"]

FORCE_DEBOUNCE_S = 0.05  # a wrist force must stay above its limit this long to count
MAX_BASE_TILT_DEG = 20.0  # an object tilted more than this has no floor heading to stand by
# more than this from its slot's heading, what is held is not the slot's object: the bays hold bags
# turned up to 8 deg, and the hooks turn one further (8 deg by one grasp; 16 deg after the grasp,
# the heft and the let-go of a half CTB taken in both hands)
MAX_SQUARE_TURN_DEG = 25.0


def heading_of(pose: Pose) -> float:
    """The yaw of the object's +x axis on the floor (rad)."""
    x_axis = rotation_of(pose).apply([1.0, 0.0, 0.0])
    if math.degrees(math.asin(min(1.0, abs(float(x_axis[2]))))) > MAX_BASE_TILT_DEG:
        raise ValueError(f"the object's front points {math.degrees(math.asin(min(1.0, abs(x_axis[2])))):.0f} deg "
                         f"off the floor plane (> {MAX_BASE_TILT_DEG:g}): no standing place by it")
    return math.atan2(float(x_axis[1]), float(x_axis[0]))


def standing_height(object_pose: Pose, reach_top: float) -> float:
    """The carriage's height (m) for working on an object: lowered while the object's frame is
    at most ``reach_top`` above the floor (what the arms reach with the carriage down), lifted
    by the excess above it, within the slide's range (a higher object stays out of reach)."""
    lo, hi = CARRIAGE_Z_RANGE
    return min(hi, max(lo, float(object_pose.position[2]) - reach_top))


def base_pose_near(object_pose: Pose, stand_off: Sequence[float], reach_top: float | None = None) -> dict[str, float]:
    """Carriage joint targets (odom x, y, yaw) that put the base at ``stand_off`` = (x, y,
    yaw_deg) in the object's floor frame (its heading, origin under its centre); with
    ``reach_top``, its height too (:func:`standing_height`)."""
    dx, dy, dyaw_deg = (float(v) for v in stand_off)
    psi = heading_of(object_pose)
    c, s = math.cos(psi), math.sin(psi)
    px, py = float(object_pose.position[0]), float(object_pose.position[1])
    yaw = math.remainder(psi + math.radians(dyaw_deg), 2 * math.pi)
    x_name, y_name, z_name, yaw_name = CARRIAGE_JOINTS
    out = {x_name: px + c * dx - s * dy, y_name: py + s * dx + c * dy, yaw_name: yaw}
    if reach_top is not None:
        out[z_name] = standing_height(object_pose, reach_top)
    return out


def turned_to(pose: Pose, heading: float, about: Sequence[float]) -> Pose:
    """``pose`` turned about the vertical through ``about`` ([x, y] in its floor frame) until
    its +x axis has the floor heading ``heading`` (rad)."""
    psi = heading_of(pose)
    yaw = Rotation.from_euler("z", math.remainder(heading - psi, 2 * math.pi))
    position = np.asarray(pose.position, dtype=float)
    pivot = position + Rotation.from_euler("z", psi).apply([float(about[0]), float(about[1]), 0.0])
    return pose_from(pivot + yaw.apply(position - pivot), yaw * rotation_of(pose))


@register_task("move_near_object")
class MoveNearObject(MoveToStation):
    """A station's posture (neck, waist, arms) with the base placed relative to an object: the
    live template, or the pose a step planned with (``reference_step``: a bag that is being
    pulled moves with the hand, so the standing places of the pull are the bag's as it was
    before the grasp); or relative to a slot of the map, to look before anything is seen."""

    params = MoveToStation.params + (
        Param("object", str, "", doc="the template the base is placed by"),
        Param("slot", str, "", doc="or a slot of the map (where to stand and look before anything is seen)"),
        Param("stand_off", list, required=True, length=3, doc="[x, y, yaw_deg]: the base in the object's floor frame"),
        Param("reach_top_m", float, 0.0, (0.0, 3.0), doc="the highest the object's frame may be above the floor "
              "for the arms to work it with the carriage lowered: a higher object lifts the carriage by the "
              "excess (0: the carriage keeps the station's height)"),
        Param("reference_step", str, "", doc="use the object's pose of this step's first plan, not the live template"),
        Param("max_move_m", float, 3.0, (0.05, 5.0), doc="refuse a standing place farther than this from the base"),
        Param("wait_s", float, 5.0, (0.0, 120.0), doc="how long to wait for the object's template"),
        Param("square_to", str, "", doc="a slot of the map: the object, held, is turned about ``turn_about`` to "
              "face the way the slot does (a bag turned in its bay leaves the shelf's edge one corner first "
              "and rolls off it; squared, its back leaves the edge all at once)"),
        Param("turn_about", list, [0.0, 0.0], length=2, doc="[x, y] in the object's floor frame: the point it turns about "
              "(where the hand holds it)"),
        Param("keep_height", bool, False, doc="the carriage stays no lower than it is (a bag the slide lifted "
              "until it hung in the hook is not let down onto the ledge it is leaving)"),
        Param("from_base", bool, False, doc="stand_off is a step from where the base stands now (x, y along the "
              "object's floor axes, yaw added), not a place by the object (a hand hooked on a bag drawn an unknown "
              "length steps relative to where the draw stopped); the height still follows reach_top_m"),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        self._since, self._started, self._event = self.now, False, event
        return self.update()

    def on_resume(self) -> None:
        if self._started:
            super().on_resume()

    def update(self) -> str | None:
        if self._started:
            return super().update()
        live = self.p["object"] and not self.p["reference_step"]
        if live and self.p["object"] not in self.services.scene and self.now - self._since < self.p["wait_s"]:
            return None  # the template went stale while the robot was not looking: give perception a moment
        self._started = True
        super().on_start(self._event)
        return None

    def goal_joints(self) -> dict[str, float] | None:
        joints = super().goal_joints()
        if joints is None:
            return None
        pose = self._object_pose()
        if pose is None:
            return None
        if self.p["square_to"]:
            pose = self._squared(pose)
            if pose is None:
                return None
        offset = self.p["stand_off"]
        try:
            base = base_pose_near(pose, offset, self.p["reach_top_m"] or None)
        except ValueError as exc:
            self.finish("failed", reason="no_standing_place", detail=str(exc))
            return None
        if self.p["from_base"]:
            base.update(self._stepped(heading_of(pose), offset))
        z_name = CARRIAGE_JOINTS[2]
        if self.p["keep_height"]:
            here_z = self.services.robot.joint_state().get(z_name)
            base[z_name] = max(base.get(z_name, joints.get(z_name, here_z)), here_z)
        here = self.services.robot.base_in_odom().position
        move = float(np.hypot(base[CARRIAGE_JOINTS[0]] - here[0], base[CARRIAGE_JOINTS[1]] - here[1]))
        if move > self.p["max_move_m"]:
            self.finish("failed", reason="no_standing_place",
                        detail=f"the place by {self.p['object']} is {move:.2f} m away (> {self.p['max_move_m']:g} m)")
            return None
        return {**joints, **base}

    def _stepped(self, heading: float, step: Sequence[float]) -> dict[str, float]:
        """The carriage's x, y and yaw targets a step ``step`` = (x, y, yaw_deg) from where they
        are now, x and y along the floor axes of an object with heading ``heading``."""
        x_name, y_name, _, yaw_name = CARRIAGE_JOINTS
        state = self.services.robot.joint_state()
        dx, dy, dyaw_deg = (float(v) for v in step)
        c, s = math.cos(heading), math.sin(heading)
        return {x_name: state.get(x_name) + c * dx - s * dy, y_name: state.get(y_name) + s * dx + c * dy,
                yaw_name: math.remainder(state.get(yaw_name) + math.radians(dyaw_deg), 2 * math.pi)}

    def _squared(self, pose: Pose) -> Pose | None:
        """The object's pose turned about ``turn_about`` to the heading of slot ``square_to``."""
        slot, _ = slot_frame(self, self.p["square_to"])
        if slot is None:
            self.finish("failed", reason="bad_params", detail=f"square_to must be a slot of the map "
                        f"({', '.join(sorted(self.services.slots))}), got {self.p['square_to']!r}")
            return None
        try:
            psi = heading_of(pose)
        except ValueError as exc:
            self.finish("failed", reason="no_standing_place", detail=str(exc))
            return None
        turn = math.remainder(heading_of(slot) - psi, 2 * math.pi)
        if abs(turn) > math.radians(MAX_SQUARE_TURN_DEG):
            self.finish("failed", reason="no_standing_place", detail=f"{self.p['object']} is turned "
                        f"{math.degrees(turn):.0f} deg from slot {self.p['square_to']} (> {MAX_SQUARE_TURN_DEG:g})")
            return None
        return turned_to(pose, heading_of(slot), self.p["turn_about"])

    def _object_pose(self) -> Pose | None:
        s, obj, step = self.services, self.p["object"], self.p["reference_step"]
        if bool(obj) == bool(self.p["slot"]):
            self.finish("failed", reason="bad_params", detail="give one of object and slot")
            return None
        if self.p["slot"]:
            pose, why = slot_frame(self, self.p["slot"])
            if pose is None:
                self.finish("failed", reason="bad_params", detail=why)
            return pose
        if step:
            pose = memory_of(self).reference(step).get(obj)
            if pose is None:
                self.finish("failed", reason="no_reference", detail=f"step {step!r} left no estimate of {obj}")
            return pose
        if obj not in s.scene:
            self.finish("failed", reason="no_template", detail=f"no template for {obj} in the scene")
            return None
        return s.scene.get(obj).pose


@register_task("pull_near_object")
class PullNearObject(MoveNearObject):
    """Draws what a hand holds out by backing the base off to a standing place relative to it
    (the carriage within its limits, the arm held), watching the wrist force: more than the
    template's expected wrench for its pull waypoint (a strap still latched, a snag) stops the
    move and ends ``unexpected_force`` instead of dragging the rack."""

    params = MoveNearObject.params + (
        Param("template", str, required=True, doc="the template of what the hand holds (not its instance: the"
              " hand on the handle may hide the marker, and the template does not change)"),
        Param("waypoint_set", str, required=True),
        Param("waypoint", str, "pull", doc="the waypoint whose wrench.force_max bounds the pull"),
    )

    def setup(self) -> None:
        self._side: Side | None = None  # the pulling hand, once the template named it

    def on_start(self, event: ElementEvent) -> str | None:
        try:
            wset = self.services.scene.library.get(self.p["template"]).waypoint_set(self.p["waypoint_set"])
            wp = next(w for w in wset.waypoints if w.name == self.p["waypoint"])
        except (KeyError, StopIteration):
            self.finish("failed", reason="bad_template",
                        detail=f"no waypoint {self.p['waypoint']!r} in {self.p['template']}/{self.p['waypoint_set']}")
            return None
        if wp.wrench is None or not np.isfinite(wp.wrench.force_max):
            self.finish("failed", reason="bad_template", detail=f"{self.p['template']}/{wp.name} gives no force_max")
            return None
        self._side = wp.side
        self._force_max = wp.wrench.force_max
        self._over_since: float | None = None
        self._peak = 0.0
        return super().on_start(event)

    def update(self) -> str | None:
        assert self._side is not None
        force = force_magnitude(self.services.robot.wrist_wrench(self._side))
        self._peak = max(self._peak, force)
        if force <= self._force_max:
            self._over_since = None
        else:
            self._over_since = self.now if self._over_since is None else self._over_since
            if self.now - self._over_since >= FORCE_DEBOUNCE_S:
                self.services.robot.stop()
                self.finish("failed", reason="unexpected_force",
                            detail=f"pull: wrist force {force:.1f} N above the expected {self._force_max:.1f} N",
                            force_n=round(force, 1))
                return None
        outcome = super().update()
        if outcome == "done":
            self.arrived()
            return None
        return outcome

    def arrived(self) -> None:
        """The base stands where the move went (called every tick until the Task finishes)."""
        self.finish("done", peak_force_n=round(self._peak, 1))
