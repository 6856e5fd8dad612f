"""Weighing a bag before it is pulled: is it light enough for one hand?

A bag lying flat on its shelf, hooked by its front handle, is hefted: the carriage's slide
raises the robot by small steps, the arm held. Until the bag's front leaves the shelf, each
step puts more weight on the wrist; once the front is off, the bag rests on its back bottom
edge alone and a step adds no more. What the hand then bears vertically is no weight: the hook
also pulls the handle sideways and the shelf's friction at the edge holds against that (a
slippery bag bore 0.25 of its weight on the hand, a rough one 0.66). The bag's moments about
that edge do weigh it, whatever the friction: the edge's own force has none, so the hand's
wrench about the edge balances the weight's, the weight at the box's middle
(:func:`weight_on_edge`). Where the edge and the middle are, the robot sees: the bag's markers,
looked at once it hangs still (raised, the bag turns about the handle and its back slides along
the shelf, or sticks, by its friction), and the slot's shelf. The hand's wrench is its wrist
sensor, where the sensor is its own kinematics. Weighed later the bag cannot be: pulled onto the
ledge, it lies across the ledge's edge (an 11.7 kg bag read 27 N there). The slide then goes
back down until the hand bears what it bore before, the bag lying as it lay."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from flight.geometry import rotation_of
from flight.robot.description import ARM_PAYLOAD_N, CARRIAGE_Z_RANGE
from flight.robot.interface import Pose
from flight.robot.joints import CARRIAGE_JOINTS, WRIST_SITES
from flight.task_library.bag_size import bag_box
from flight.task_library.holding import SIDES, WristWindow, weight_over_tare
from flight.task_library.memory import Weighing, memory_of
from flight.task_library.sightings import Sightings
from flight.task_library.slide import move_slide, slide_z, stopped_by_fault
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["CheckBagWeight", "HeftBag", "RestingEdge", "weight_on_edge"]


def weight_on_edge(force: np.ndarray, torque: np.ndarray, sensor: np.ndarray, edge: "RestingEdge") -> float:
    """The weight (N) of a box resting on ``edge`` alone and held by a hand whose wrist reads
    ``force`` and ``torque`` (what the hand exerts, odom axes, the torque about ``sensor``): the
    hand's moment about the edge against the weight's (the edge's own force has none)."""
    moment = np.asarray(torque, dtype=float) + np.cross(np.asarray(sensor, dtype=float) - edge.point,
                                                        np.asarray(force, dtype=float))
    return -float(moment @ edge.axis) / edge.lever


@dataclass(frozen=True)
class RestingEdge:
    """Where a box seen at a pose rests on its shelf: a ``point`` (odom) of its back bottom edge,
    the edge's ``axis`` (the box's +y, levelled) and how far in front of it the box's middle lies
    (``lever``, m, level: the weight's arm about the edge), and how far the box is turned front up
    (``tilt``, rad)."""

    point: np.ndarray
    axis: np.ndarray
    lever: float
    tilt: float

    @classmethod
    def of(cls, pose: Pose, body: tuple[float, ...], body_at: np.ndarray, shelf_z: float) -> "RestingEdge":
        """The edge of the box of half extents ``body`` centred at ``body_at`` in the template's
        frame (placed at ``pose``), its back face's middle line meeting the shelf at ``shelf_z``
        (odom): the template's box may reach below a smaller bag's bottom, the shelf tells it."""
        rot, origin = rotation_of(pose), np.asarray(pose.position, dtype=float)
        up = rot.apply([0.0, 0.0, 1.0])
        back = origin + rot.apply([body_at[0] - body[0], body_at[1], 0.0])
        bottom = (shelf_z - back[2]) / up[2]  # template z of the back face's foot
        point = back + bottom * up
        middle = origin + rot.apply([body_at[0], body_at[1], (bottom + body_at[2] + body[2]) / 2])
        x = rot.apply([1.0, 0.0, 0.0])
        out = np.array([x[0], x[1], 0.0]) / math.hypot(x[0], x[1])
        return cls(point, np.array([-out[1], out[0], 0.0]), float((middle - point) @ out),
                   math.atan2(x[2], math.hypot(x[0], x[1])))


@register_task("heft_bag")
class HeftBag(Task):
    """Raises the carriage in steps of ``step_m`` (up to ``max_rise_m``) while each step puts
    more than ``gain_n`` more weight on the ``side`` wrist, reading the wrist settled after each
    (read in the motion, the wrist swings over what it bears). Once a step adds no more, the bag
    hangs on its back edge: it is weighed (:func:`weight_on_edge`) where a sighting ``fresh_s``
    after the arm stopped puts the ``object`` (the filter's window then holds only the still bag;
    none within ``wait_s`` more: where it was last seen) on the ``slot``'s shelf. Then the slide goes
    back down until the wrist bears what it bore at the start (lowered on, the hand would press
    the bag onto the shelf: the heft drew it nearer the palm). Ends ``heavy`` when the weight is
    over what one arm may carry (``payload_n`` × ``margin``) or the hand alone bears that before
    the front is off, else ``light``. A load over ``max_weight_n`` is the bag caught on the rack
    above: the rise stops and the Task fails ``unexpected_force``."""

    outcomes = ("light", "heavy", "failed")
    params = (
        Param("side", str, "right", choices=SIDES),
        Param("slot", str, required=True, doc="the slot whose shelf the bag lies on"),
        Param("object", str, "ctb", doc="the bag's template"),
        Param("body", str, "body", doc="the template's box that is the bag"),
        Param("fresh_s", float, 1.5, (0.0, 30.0), doc="the bag is weighed where a sighting captured this long "
              "after the arm stopped puts it"),
        Param("wait_s", float, 5.0, (0.0, 60.0), doc="how much longer to wait for that sighting"),
        Param("step_m", float, 0.01, (0.002, 0.05), doc="each rise of the slide"),
        Param("max_rise_m", float, 0.1, (0.01, 0.3), doc="the most the slide rises"),
        Param("gain_n", float, 2.0, (0.1, 50.0), doc="a rise adding less weight than this: the front is off the shelf"),
        Param("payload_n", float, ARM_PAYLOAD_N, (1.0, 1000.0), doc="N one arm may carry"),
        Param("margin", float, 0.9, (0.1, 1.0), doc="share of the payload a hefted bag may weigh for one hand "
              "(the estimate's error: a bag's centre of mass off its middle)"),
        Param("max_weight_n", float, 150.0, (10.0, 1000.0), doc="N over the tare: more is the bag caught, not weighed"),
        Param("speed", float, 0.3, (0.05, 1.0), doc="share of the slide's command speed"),
        Param("settle_s", float, 0.5, (0.0, 5.0), doc="after each rise, for the arm to settle under the load"),
        Param("window_s", float, 0.3, (0.05, 5.0), doc="the load is read over this window, the arm still"),
    )
    repeat_safe = True  # it starts from where the slide stands and returns there

    def setup(self) -> None:
        self._seen = Sightings(self.services.bus, self.p["object"])

    def on_start(self, event: ElementEvent) -> str | None:
        box, why = bag_box(self, self.p["object"], self.p["body"], self.p["slot"])
        if box is None:
            self.finish("failed", reason="bad_params", detail=why)
            return None
        self._box = box  # as the grasp saw it
        self._z0 = self._slide_z()
        self._loads: list[float] = []
        self._moving, self._weighing, self._verdict = False, False, ""
        self._weighed: dict[str, float | bool | None] = {"weight_n": None}
        self._still = self.now
        self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])
        return None

    def update(self) -> str | None:
        robot = self.services.robot
        if stopped_by_fault(self, self._moving):
            return None
        if self._moving:
            status = robot.trajectory_status()
            load = weight_over_tare(self, np.asarray(robot.wrist_wrench(self.p["side"]).force, dtype=float))
            if self._verdict and status.active and self._loads and load <= self._loads[0] + self.p["gain_n"]:
                robot.stop()  # down as far as the hand bore at the start: the bag rests, the hand not pressing it
                self._moving = False
                self._finish()
                return None
            if not self._verdict and load > self.p["max_weight_n"]:
                robot.stop()
                self.finish("failed", reason="unexpected_force", detail=f"the wrist carries {load:.0f} N over its "
                            f"tare as the slide rises (> {self.p['max_weight_n']:g} N): the bag is caught",
                            weight_n=round(load, 1))
                return None
            if status.active:
                return None
            self._moving, self._still = False, self.now
            if self._verdict:
                self._finish()
                return None
            self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])
        if self._weighing:
            if self._window.sample():
                self._weigh()
            return None
        if not self._window.sample():
            return None
        load = weight_over_tare(self, self._window.mean())
        self._loads.append(load)
        if load > self._heavy_n():
            self._conclude("heavy")  # the front alone is more than one arm may carry
            return None
        risen = self._slide_z() - self._z0
        room = min(self.p["max_rise_m"] - risen, CARRIAGE_Z_RANGE[1] - self._slide_z())
        growing = len(self._loads) < 2 or load - self._loads[-2] > self.p["gain_n"]
        if growing and room > 1e-3:
            self._move_to(self._slide_z() + min(self.p["step_m"], room))
            return None
        self._weighing = True
        self._weigh()
        return None

    def on_pause(self) -> None:
        self.services.robot.stop()

    def on_resume(self) -> None:
        self._moving, self._still = False, self.now
        self._window = WristWindow(self, self.p["side"], self.p["window_s"], self.p["settle_s"])
        if self._verdict:
            self._conclude(self._verdict)  # on back down

    def _weigh(self) -> None:
        """Weigh the hanging bag once it is seen still, then conclude. Not seen within the wait
        (a hand over a half CTB's markers), it is weighed where it was last seen: before the rise,
        its edge further back than it is now, which weighs it heavier (+13 to +45 % so measured)."""
        seen = self._seen.latest
        fresh = seen is not None and seen.stamp >= self._still + self.p["fresh_s"]
        if not fresh and self.now - self._still < self.p["fresh_s"] + self.p["wait_s"]:
            return
        if fresh and seen is not None:
            box = self._box.seen_at(seen.pose)
        else:
            box, _ = bag_box(self, self.p["object"], self.p["body"], self.p["slot"])
            box = box if box is not None else self._box
        edge = RestingEdge.of(box.pose, box.body.size, np.asarray(box.body.pose.position, dtype=float), box.shelf_z)
        force, torque = self._window.mean(), self._window.mean_torque()
        tare = self.services.tares.get(self.p["side"])
        if tare is not None:
            force, torque = force - tare.force, torque - tare.torque
        s = self.services
        state = s.robot.joint_state()
        site = s.planner.site_pose(self.p["side"], state, WRIST_SITES[self.p["side"]])
        sensor = np.asarray(site.position, dtype=float)
        yaw = Rotation.from_euler("z", state.get(CARRIAGE_JOINTS[3]))  # the wrench is in the base frame
        weight = weight_on_edge(yaw.apply(force), yaw.apply(torque), sensor, edge)
        self._weighed = {"weight_n": round(weight, 1), "tilt_deg": round(math.degrees(edge.tilt), 1),
                         "lever_m": round(edge.lever, 3), "seen_anew": fresh}
        self._conclude("heavy" if weight > self._heavy_n() else "light")

    def _heavy_n(self) -> float:
        return self.p["payload_n"] * self.p["margin"]

    def _conclude(self, verdict: str) -> None:
        """The bag is weighed: stop, and take the slide back down to where the Task began."""
        self.services.robot.stop()
        self._verdict, self._weighing = verdict, False
        self._risen = self._slide_z() - self._z0
        if self._risen <= 1e-3:
            self._finish()
            return
        self._move_to(self._z0)

    def _finish(self) -> None:
        weight = self._weighed["weight_n"]
        memory_of(self).weighed(self.p["object"], Weighing(None if weight is None else float(weight),
                                                           round(self._loads[-1], 1)))
        self.finish(self._verdict, **self._weighed, load_n=round(self._loads[-1], 1),
                    heavy_over_n=round(self._heavy_n(), 1), risen_mm=round(self._risen * 1e3, 1),
                    loads_n=[round(x, 1) for x in self._loads])

    def _move_to(self, z: float) -> None:
        move_slide(self, z, self.p["speed"])
        self._moving = True

    def _slide_z(self) -> float:
        return slide_z(self)


@register_task("check_bag_weight")
class CheckBagWeight(Task):
    """Ends ``within`` when the last heft of ``object`` weighed it at ``max_n`` or less, else
    ``over`` (also when the heft stopped on the hand's load alone, the bag's front still on the
    shelf: unweighed, such a bag is over); ``failed`` (``no_weight``) when it was never weighed. What two hooks on the front handle hold depends on how the bag hangs from it
    (bag_size.py): the Block gives each height its own ``max_n``."""

    outcomes = ("within", "over", "failed")
    params = (
        Param("object", str, "ctb"),
        Param("max_n", float, required=True, range=(1.0, 1000.0), doc="the most the bag may weigh"),
    )

    def on_start(self, event: ElementEvent) -> str | None:
        weighed = memory_of(self).weighing(self.p["object"])
        if weighed is None:
            self.finish("failed", reason="no_weight", detail=f"{self.p['object']} was not weighed this mission")
            return None
        if weighed.weight_n is None:
            self.finish("over", detail=f"the hand alone bore {weighed.load_n:.1f} N before the bag's front left "
                        f"the shelf: not weighed, more than {self.p['max_n']:g} N", load_n=weighed.load_n)
            return None
        verdict = "within" if weighed.weight_n <= self.p["max_n"] else "over"
        self.finish(verdict, weight_n=weighed.weight_n, max_n=self.p["max_n"])
        return None
