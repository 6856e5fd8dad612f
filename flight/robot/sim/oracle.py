"""Ground truth of the simulated world, for the scenario harness and tests only.

The autonomy never sees this (tests/robot/test_ground_truth_guard.py enforces it): it judges
success (is the strap released? how far did the bag come out? is it in the robot's hand?) and
injects faults. The bag's displacement counts from where the world built it, out of its bay.
"""

from __future__ import annotations

from collections.abc import Collection

import mujoco
import numpy as np

from flight.robot.interface import FaultState, Pose, RobotInterface
from flight.robot.sim.physics import Simulation
from flight.robot.sim.restraint import WOUND_SLACK
from flight.robot.sim.world_spec import BAY_HALF_WIDTH, RACK_BACK_X, RACK_FRONT_X, SLOTS
from shared.rack_map import box_name

__all__ = ["WorldOracle", "descends_from"]

_OBJECT_BODIES = {"ctb": "ctb", "restraint": "restraint"}
_CLEAR_MARGIN = 0.01  # m: the bag's rearmost point this far in front of the rack's front
_FLOOR_Z = 0.05  # m: a bag whose lowest point is below this is on the floor
_HANDS = ("r_hand", "l_hand")
_CARRIAGE = "carriage"  # the robot's root body: its platform and column (not the arms, which touch a bag let go)
_SHELVES = {"lower": "rack_shelf", "upper": "rack_upper_shelf"}  # the geom each shelf's bays stand on
_BAY_MARGIN = 0.01  # m: a bag corner this far outside a bay's walls (or under its shelf's top) still counts in it


def _quat(mat: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat).reshape(9))
    return q


def descends_from(model: mujoco.MjModel, body: int, ancestors: Collection[int]) -> bool:
    """Whether ``body`` is one of ``ancestors`` or hangs below one of them."""
    while body > 0:
        if body in ancestors:
            return True
        body = int(model.body_parentid[body])
    return False


class WorldOracle:
    """True poses (odom = MuJoCo world), restraint state, bag displacement, fault injection."""

    def __init__(self, sim: Simulation, robot: RobotInterface | None = None) -> None:
        self.sim = sim
        self.robot = robot
        w = sim.world
        self._bodies = {name: w.body(body) for name, body in _OBJECT_BODIES.items()}
        # a rack's labels, where the world has them: their body's frame is their object frame
        self._bodies.update({rack: b for rack in w.racks if (b := w.body(f"{rack}_labels")) >= 0})
        strap = w.joint("restraint_strap_slide")
        self._strap_adr = int(sim.model.jnt_qposadr[strap])
        # wound in to its stop, the buckle housing is out of the bag's way (the world is built so)
        self._clear_travel = float(sim.model.jnt_range[strap][1]) - WOUND_SLACK
        self._bag_start = w.bag_start[0].copy()
        self._rack_rot, self._rack_shift = w.rack
        self._outward = self._rack_rot @ np.array([-1.0, 0.0, 0.0])  # out of the bay, towards the robot
        m = sim.model
        bag = self._bodies["ctb"]
        self._bag_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == bag and m.geom_contype[g]}
        self._bag_box = w.geom("ctb_box")
        hands = {w.body(h) for h in _HANDS}
        self._hand_geoms = {g for g in range(m.ngeom) if descends_from(m, int(m.geom_bodyid[g]), hands)}
        carriage = w.body(_CARRIAGE)
        self._carriage_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == carriage}
        self._floor = w.geom("floor")
        self._shelves = {(rack, shelf): w.geom(box_name(rack, name)) for rack in w.racks
                         for shelf, name in _SHELVES.items()}

    # ------------------------------------------------------------------ poses
    def object_names(self) -> tuple[str, ...]:
        return tuple(self._bodies)

    def object_pose(self, name: str) -> Pose:
        if name not in self._bodies:
            raise KeyError(f"unknown object {name!r}; known: {sorted(self._bodies)}")
        self.sim.sync_kinematics()
        b = self._bodies[name]
        return Pose(self.sim.data.xpos[b].copy(), self.sim.data.xquat[b].copy())

    def template_pose(self, name: str) -> Pose:
        """Where an object's template frame really is: a bag's by its front handle (what its
        markers place; a half CTB's lower than its centre), any other object's its body's."""
        pose = self.object_pose(name)
        lifts = [lift for body, lift in self.sim.world.slot_bags.values() if body == name]
        if not lifts:
            return pose
        r = self.sim.data.xmat[self._bodies[name]].reshape(3, 3)
        return Pose(pose.position + r @ lifts[0], pose.quaternion)

    def marker_pose(self, marker_id: int) -> Pose:
        """Where the printed marker really is (marker frame: origin on the printed face)."""
        if marker_id not in self.sim.world.marker_geom:
            raise KeyError(f"no marker {marker_id} in the world")
        self.sim.sync_kinematics()
        g = self.sim.world.marker_geom[marker_id]
        r = self.sim.data.geom_xmat[g].reshape(3, 3)
        half_t = float(self.sim.model.geom_size[g][2])
        return Pose(self.sim.data.geom_xpos[g] + r[:, 2] * half_t, _quat(r))

    def slot_bags(self) -> dict[str, list[float]]:
        """Slot -> where the bag in it really is (its template's frame: what its markers place)."""
        self.sim.sync_kinematics()
        out = {}
        for slot, (body, lift) in self.sim.world.slot_bags.items():
            b = self.sim.world.body(body)
            r = self.sim.data.xmat[b].reshape(3, 3)
            out[slot] = [float(v) for v in self.sim.data.xpos[b] + r @ lift]
        return out

    def marker_ids(self) -> tuple[int, ...]:
        return tuple(sorted(self.sim.world.marker_geom))

    # ------------------------------------------------------------------ restraint and bag
    def strap_travel(self) -> float:
        """How far the retractor has pulled the strap (m)."""
        return float(self.sim.data.qpos[self._strap_adr])

    def strap_latched(self) -> bool:
        return self.sim.latched

    def strap_released(self) -> bool:
        """Unlatched and retracted clear of the bag."""
        return not self.sim.latched and self.strap_travel() > self._clear_travel

    def wind_in_strap(self) -> None:
        """Unlatch the strap and put it at its stop at once (a test's set-up, not a release)."""
        m, d = self.sim.model, self.sim.data
        d.eq_active[m.equality("restraint_latch").id] = 0
        d.qpos[self._strap_adr] = self._clear_travel + WOUND_SLACK
        mujoco.mj_forward(m, d)

    def button_travel(self) -> float:
        return self.sim.button_travel()

    def bag_displacement(self) -> float:
        """How far the bag's centre has come out of its bay since the start (m, along the true
        rack's outward direction)."""
        return float((self.object_pose("ctb").position - self._bag_start) @ self._outward)

    def bag_corners(self) -> np.ndarray:
        """The bag body's eight corners in odom (handles left out)."""
        self.sim.sync_kinematics()
        g = self._bag_box
        r = self.sim.data.geom_xmat[g].reshape(3, 3)
        half = self.sim.model.geom_size[g]
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self.sim.data.geom_xpos[g] + (signs * half) @ r.T

    def bag_clear(self) -> bool:
        """The whole bag is in front of the true rack's front (its ledge)."""
        in_rack = (self.bag_corners() - self._rack_shift) @ self._rack_rot  # the map's frame
        return bool(in_rack[:, 0].max() < self.sim.world.rack_front_x - _CLEAR_MARGIN)

    def bag_bay(self) -> str | None:
        """The slot whose bay holds the whole bag body (every corner between its walls, its
        shelf and the shelf above, behind its rack's front), or None."""
        corners = self.bag_corners()
        for name, slot in SLOTS.items():
            rot, shift = self.sim.world.racks[slot.rack]
            in_rack = (corners - shift) @ rot  # the layout's frame
            if in_rack[:, 0].min() < RACK_FRONT_X - _BAY_MARGIN or in_rack[:, 0].max() > RACK_BACK_X + _BAY_MARGIN:
                continue
            if (np.all(np.abs(in_rack[:, 1] - slot.y) <= BAY_HALF_WIDTH + _BAY_MARGIN)
                    and in_rack[:, 2].min() >= slot.shelf_top - _BAY_MARGIN
                    and in_rack[:, 2].max() <= slot.shelf_top + slot.headroom + _BAY_MARGIN):
                return name
        return None

    def bag_on_shelf(self, slot: str) -> bool:
        """The bag touches the shelf slot ``slot``'s bay stands on."""
        return self._touching({self._shelves[SLOTS[slot].rack, SLOTS[slot].shelf]})

    def bag_in_hand(self) -> bool:
        """A hand's geom touches the bag."""
        return bool(self._touching(self._hand_geoms))

    def bag_on_floor(self) -> bool:
        return self._touching({self._floor}) or float(self.bag_corners()[:, 2].min()) < _FLOOR_Z

    def bag_on_robot(self) -> bool:
        """The bag lies on the carriage (its platform or column), out of the hands: fallen out of
        the hook. An arm touching a bag it has just let go in its bay is not this."""
        return self._touching(self._carriage_geoms) and not self.bag_in_hand()

    def bag_held(self) -> bool:
        """In the robot's hand and off the floor."""
        return self.bag_in_hand() and not self.bag_on_floor()

    def _touching(self, geoms: set[int]) -> bool:
        d = self.sim.data
        for g1, g2 in zip(d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]):
            if (g1 in self._bag_geoms and g2 in geoms) or (g2 in self._bag_geoms and g1 in geoms):
                return True
        return False

    def bag_offset(self) -> np.ndarray:
        return self.object_pose("ctb").position - self._bag_start

    def estop(self) -> FaultState | None:
        return None if self.robot is None else self.robot.fault_state()

    # ------------------------------------------------------------------ faults
    def inject(self, fault: object) -> None:
        """Add a fault now (faults with ``on_build`` edit the compiled model in place)."""
        self.sim.world.hooks.append(fault)
        if hasattr(fault, "on_build"):
            fault.on_build(self.sim.world)

    def faults(self) -> tuple[object, ...]:
        return tuple(self.sim.world.hooks)
