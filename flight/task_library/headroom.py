"""Whether the room a grasp's hand needs by an object is clear of the rack, from what the robot sees.

A grasp template works only where its hand fits: the hook from above a bag's front handle needs
the space over the handle, which a bag deep in a bay of the upper shelf does not have (the rack's
top is a few mm above the handle). The check is the perceived template (the bag as perception
placed it) against the map's boxes (``ops/map.yaml``), never the simulator's truth: a region
given in the object's frame, grown by a margin, must not overlap any box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from, rotation_of
from flight.planning.world import MapBox
from flight.robot.interface import Pose
from flight.robot.joints import CARRIAGE_JOINTS
from flight.task_library.sightings import Sightings
from flight.task_library.standing import PullNearObject
from flight.taskforce import ElementEvent, Param, Task, register_task

__all__ = ["CheckHeadroom", "DrawUntilRoom", "levelled", "region_blocked"]


def _overlap(c1: np.ndarray, r1: np.ndarray, h1: np.ndarray, c2: np.ndarray, r2: np.ndarray, h2: np.ndarray) -> bool:
    """Two oriented boxes (centre, rotation matrix whose columns are the axes, half sizes)
    overlap: no separating axis among their 15 candidates."""
    axes = [r1[:, i] for i in range(3)] + [r2[:, i] for i in range(3)]
    axes += [np.cross(r1[:, i], r2[:, j]) for i in range(3) for j in range(3)]
    d = c2 - c1
    for axis in axes:
        n = float(np.linalg.norm(axis))
        if n < 1e-9:
            continue  # parallel edges: the face axes already cover it
        a = axis / n
        reach1 = float(np.sum(h1 * np.abs(r1.T @ a)))
        reach2 = float(np.sum(h2 * np.abs(r2.T @ a)))
        if abs(float(d @ a)) > reach1 + reach2:
            return False
    return True


def region_blocked(object_pose: Pose, region: Sequence[Sequence[float]], boxes: Sequence[MapBox],
                   margin: float = 0.0) -> list[str]:
    """The map boxes that reach into ``region`` ([[x0, y0, z0], [x1, y1, z1]], corners in the
    object's frame) grown by ``margin`` on every side."""
    lo, hi = (np.asarray(c, dtype=float) for c in region)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(hi > lo) or not np.all(np.isfinite([lo, hi])):
        raise ValueError(f"region must be [[x0, y0, z0], [x1, y1, z1]] with x1 > x0, y1 > y0, z1 > z0, got {region!r}")
    rot = rotation_of(object_pose)
    centre = np.asarray(object_pose.position, dtype=float) + rot.apply((lo + hi) / 2)
    half = (hi - lo) / 2 + margin
    return [b.name for b in boxes
            if _overlap(centre, rot.as_matrix(), half, np.asarray(b.pose.position, dtype=float),
                        rotation_of(b.pose).as_matrix(), np.asarray(b.half_size, dtype=float))]


def levelled(pose: Pose, about: Sequence[float]) -> Pose:
    """``pose`` tipped back upright (its +z up) about the point ``about`` (in its own frame): where
    a bag tipped forward onto its front edge by a pull on its top comes to rest when let go."""
    rot = rotation_of(pose)
    up = rot.apply([0.0, 0.0, 1.0])
    axis = np.cross(up, [0.0, 0.0, 1.0])
    sin = float(np.linalg.norm(axis))
    if sin < 1e-12:
        return pose
    tilt = Rotation.from_rotvec(axis / sin * math.atan2(sin, float(up[2])))
    position = np.asarray(pose.position, dtype=float)
    pivot = position + rot.apply(np.asarray(about, dtype=float))
    return pose_from(pivot + tilt.apply(position - pivot), tilt * rot)


@register_task("check_headroom")
class CheckHeadroom(Task):
    """Ends ``room`` when the region a grasp's hand needs by the object's template is clear of
    the map's boxes, ``no_room`` when a box reaches into it (naming it). The flow that makes room
    (drawing the bag out from below) comes back here; past ``max_no_room`` times without room it
    ends ``failed`` (the bag does not come out)."""

    outcomes = ("room", "no_room", "failed")
    params = (
        Param("object", str, required=True),
        Param("region", list, required=True, doc="[[x0, y0, z0], [x1, y1, z1]] in the object's frame: where "
              "the grasp's hand goes (its approach included)"),
        Param("margin_m", float, 0.01, (0.0, 0.1), doc="the planner's clearance to the map"),
        Param("fresh_s", float, 0.0, (0.0, 30.0), doc="wait for a sighting this long after the check began "
              "(the object was just moved: not judged on where it was); 0: the template as it is"),
        Param("wait_s", float, 10.0, (0.0, 120.0), doc="how long to wait for the template (or its sighting)"),
        Param("max_no_room", int, 3, (0, 20), doc="how many times it may find no room in one run of the mission "
              "(0: room or fail)"),
    )

    def setup(self) -> None:
        self._seen = Sightings(self.services.bus, self.p["object"])
        self._no_room = 0

    def on_start(self, event: ElementEvent) -> str | None:
        self._since = self.now
        return None

    def _pose(self) -> tuple[Pose | None, float]:
        """The object's template pose, or (high in a bay the rack hides its markers from where the
        robot works, and a template no longer seen goes stale) perception's newest pose of it;
        and when it was seen."""
        scene, obj = self.services.scene, self.p["object"]
        if obj in scene:
            inst = scene.get(obj)
            return inst.pose, max(self._seen.newest, inst.stamp)
        latest = self._seen.latest
        return (None, -np.inf) if latest is None else (latest.pose, float(latest.stamp))

    def update(self) -> str | None:
        pose, seen = self._pose()
        if pose is None or (self.p["fresh_s"] > 0 and seen < self._since + self.p["fresh_s"]):
            if self.now - self._since < self.p["wait_s"] + self.p["fresh_s"]:
                return None
            self.finish("failed", reason="no_template", detail=f"no {'pose' if pose is None else 'new sighting'} "
                        f"of {self.p['object']} to judge the room by it")
            return None
        try:
            blocked = region_blocked(pose, self.p["region"], self.services.planner.world.map_boxes, self.p["margin_m"])
        except ValueError as exc:
            self.finish("failed", reason="bad_params", detail=str(exc))
            return None
        obj = self.p["object"]
        if not blocked:
            self.finish("room")
            return None
        self._no_room += 1
        if self._no_room > self.p["max_no_room"]:
            self.finish("failed", reason="no_room", detail=f"{obj}: still no room for the hand after "
                        f"{self.p['max_no_room']} tries ({', '.join(blocked)} in the way)")
            return None
        self.finish("no_room", blocked=blocked, tries=self._no_room)
        return None


@register_task("draw_until_room")
class DrawUntilRoom(PullNearObject):
    """A pull (``pull_near_object``) that stops as soon as the robot sees room: every new pose
    perception gives of the object during the move is judged, tipped back upright about
    ``rest_about`` (where it rests when let go), against the region the next grasp's hand needs,
    with ``extra_margin_m`` more than the check after it (what letting go moves it back). One
    continuous move (stopped and started again, a bag wedged under a low top breaks loose at a
    higher pull each time). The filtered pose runs behind the bag: a hooked bag comes with the
    hand, so the pose is moved on by what the base has moved since ``lag_s`` before its stamp
    (a bag that slips in the hook is judged farther out than it is: the draw stops early and the
    check after it finds no room, never a bag drawn over the shelf's edge). At ``stand_off``
    (the longest stroke) without room it ends too, and at once when perception gives no new
    pose for ``blind_s``. Ends ``done`` with ``room`` true or false and ``drawn_m``; a pull
    stopped for its force ends ``failed`` ``unexpected_force`` as the pull does."""

    params = PullNearObject.params + (
        Param("region", list, required=True, doc="[[x0, y0, z0], [x1, y1, z1]] in the object's frame (check_headroom's)"),
        Param("margin_m", float, 0.01, (0.0, 0.1)),
        Param("extra_margin_m", float, 0.02, (0.0, 0.1), doc="added to margin_m for the draw to stop"),
        Param("rest_about", list, required=True, length=3, doc="[x, y, z] in the object's frame: the edge it rests on when "
              "tipped by the pull"),
        Param("lag_s", float, 0.5, (0.0, 2.0), doc="how far the filtered pose runs behind its stamp (its window's "
              "samples are up to 1 s older)"),
        Param("blind_s", float, 2.0, (0.1, 30.0), doc="no new pose of the object this long: the draw stops (room "
              "false), never drawn on blind"),
    )

    def setup(self) -> None:
        super().setup()
        self._seen = Sightings(self.services.bus, self.p["object"])

    def _base_xy(self) -> np.ndarray:
        state = self.services.robot.joint_state()
        return np.array([state.get(n) for n in CARRIAGE_JOINTS[:2]])

    def _moved_since(self, t: float) -> np.ndarray:
        """How far the base has moved (x, y) since mission time ``t`` (the draw's start before it)."""
        times, xy = zip(*self._track)
        then = np.array([np.interp(t, times, [p[i] for p in xy]) for i in range(2)])
        return xy[-1] - then

    def on_start(self, event: ElementEvent) -> str | None:
        self._judged = self._seen.newest
        self._start_xy = self._base_xy()
        self._track: list[tuple[float, np.ndarray]] = [(self.now, self._start_xy)]
        return super().on_start(event)

    def update(self) -> str | None:
        self._track.append((self.now, self._base_xy()))
        latest = self._seen.latest
        if latest is not None and latest.stamp > self._judged:
            self._judged = float(latest.stamp)
            rest = levelled(latest.pose, self.p["rest_about"])
            ahead = self._moved_since(float(latest.stamp) - self.p["lag_s"])
            rest = Pose(np.asarray(rest.position, dtype=float) + [ahead[0], ahead[1], 0.0], rest.quaternion)
            try:
                blocked = region_blocked(rest, self.p["region"],
                                         self.services.planner.world.map_boxes,
                                         self.p["margin_m"] + self.p["extra_margin_m"])
            except ValueError as exc:
                self.services.robot.stop()
                self.finish("failed", reason="bad_params", detail=str(exc))
                return None
            if not blocked:
                self.services.robot.stop()
                self._end(room=True)
                return None
        if self.now - max(self._judged, self._track[0][0]) > self.p["blind_s"]:
            self.services.robot.stop()
            self._end(room=False, detail=f"{self.p['object']} not seen for {self.p['blind_s']:g} s")
            return None
        return super().update()

    def arrived(self) -> None:
        self._end(room=False)

    def _end(self, room: bool, **why: str) -> None:
        drawn = float(np.linalg.norm(self._base_xy() - self._start_xy))
        self.finish("done", room=room, drawn_m=round(drawn, 3), peak_force_n=round(self._peak, 1), **why)
