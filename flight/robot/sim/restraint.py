"""The bag's restraint: a strap harness fitted to the bag that is there, its buckle and latch.

A crew member tightens a strap on the bag as it sits, so the harness is built per world from the
bag's drawn pose: its bands lie on the bag's faces however the bag is shifted or turned. The
harness is one rigid body (``restraint_strap``) on a slide along the bag's lateral axis, towards
the retractor in the bay's left wall (the robot's left). It has

* the face band, across the front face at ``cross_z``, carrying the buckle housing at its free
  end (the robot's right): it stops the bag coming out and its bottom swinging out;
* the top band, over the top face just behind the front edge (behind the front handle's
  brackets): a bag pulled at its top handle pivots about the face band and lifts its back, so a
  face band alone cannot stop it tipping out; the top band can;
* a wrap round the bag's left front edge, and on the right the buckle's catch (fixed to the
  shelf beside the bag): they stop it sliding sideways.

The bands touch only the bag (explicit contact pairs) and the robot, never the rack or other
bags: the retracted harness runs into the wall as a real strap winds into its retractor. The
contact bands are not drawn; tendons from the retractor to the harness draw the visible straps,
shortening as it retracts. A latch (an equality constraint on the slide) holds the harness shut;
pushing the housing's spring-loaded button in by ``RELEASE_TRAVEL`` (``buckle_force_n``)
unlatches it (:mod:`flight.robot.sim.physics`) and the retractor's spring pulls it clear of the
bag's way out.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "BUTTON_PROUD",
    "BUTTON_Z",
    "Bay",
    "HOUSING_HALF",
    "RELEASE_FORCE",
    "RELEASE_TRAVEL",
    "RestraintSpec",
    "WOUND_SLACK",
    "build_restraint",
    "cross_z_range",
    "BUCKLE_FORCE_RANGE",
    "STRAP_TENSION_RANGE",
    "nominal_cross_z",
    "housing_pose",
    "strap_clear_travel",
]

# The buckle housing (the "restraint" object: ops/objects.yaml, restraint_buckle.yaml)
HOUSING_HALF = (0.015, 0.045, 0.075)
HOUSING_ABOVE_BAND = 0.03  # the housing's centre above the face band's
HOUSING_OFF_FACE = 0.004  # its back face this far off the bag's front face
HOUSING_IN_FROM_EDGE = 0.05  # its centre this far in from the bag's right edge
BUTTON_R = 0.009
BUTTON_PROUD = 0.006  # the button stands this far out of the housing face
BUTTON_Z = -HOUSING_ABOVE_BAND  # in the housing frame: level with the face band
BUTTON_PRELOAD = 0.003  # m of spring compression at rest
RELEASE_TRAVEL = 0.003  # m of button travel that unlatches the strap
# The bands
BAND_HALF_T = 0.004  # half thickness
BAND_HALF_H = 0.02  # half height (width of the webbing)
BAND_GAP = 0.0005  # off the bag's face when latched
TOP_BAND_X = (-0.10, -0.02)  # the top band's span behind the front face (bag x - front face x)
HANDLE_CLEAR_TOP = 0.035  # the housing stays this far below the top edge (the front handle's brackets)
WRAP_HALF_T = 0.006  # the wrap and the catch: plates along the bag's sides, from the bottom to
WRAP_TOP = 0.0  # this height (bag frame), below the side handles
INTO_WALL = 0.015  # the band runs this far into the wall's slot
CLEAR_MARGIN = 0.004  # the retracted housing's least clearance from the bag's way
RETRACT_EXTRA = 0.03  # the retractor pulls the housing this much further than just clear, room allowing
WOUND_SLACK = 0.003  # a strap within this of its stop is wound in (and its housing clear)
RETRACTOR_HALF = (0.025, 0.01, 0.04)  # the retractor, set into the left wall (bag frame axes)
RETRACTOR_PROUD = 0.001  # it stands this far out of the wall's face
RETRACTOR_DAMPING = 25.0  # N s/m: the strap winds in at about half a metre a second
RETAINED_TENSION = 0.3  # share of the tension the retractor's spring still pulls with when fully in
BAND_FRICTION = 0.8  # webbing on Nomex
BAND_SOLREF = "0.004 1"  # stiff contact: the latched strap gives millimetres, not centimetres
_STRAP_RGBA = "0.2 0.45 0.25 1"


@dataclass(frozen=True)
class RestraintSpec:
    """What a scenario's world draws for the restraint."""

    buckle_force_n: float = 15.0  # button force that releases (the world draws 10-25 N)
    strap_tension_n: float = 12.0  # the retractor's pull on the latched strap (and what winds it in)
    cross_z: float = -0.085  # the face band's height above the bag's centre (bag frame)

    def validate(self, bag_half: Sequence[float]) -> None:
        """Refuse a spec the harness cannot be built from, naming the field and its range."""
        for name, (lo, hi) in (("buckle_force_n", BUCKLE_FORCE_RANGE), ("strap_tension_n", STRAP_TENSION_RANGE)):
            if not lo <= getattr(self, name) <= hi:
                raise ValueError(f"RestraintSpec.{name} must be in [{lo:g}, {hi:g}] N, got {getattr(self, name)}")
        lo, hi = cross_z_range(bag_half)
        if not lo <= self.cross_z <= hi:
            raise ValueError(f"RestraintSpec.cross_z must be in [{lo:.3f}, {hi:.3f}] m (on the bag's face, the "
                             f"housing below the front handle), got {self.cross_z}")


RELEASE_FORCE = RestraintSpec.buckle_force_n  # the nominal buckle
NOMINAL_CROSS_SHARE = -0.085 / 0.21  # the nominal crossing, in half heights from the bag's centre
BUCKLE_FORCE_RANGE = (1.0, 100.0)  # N: what a button spring can be
STRAP_TENSION_RANGE = (1.0, 100.0)  # N: a retractor that still winds the strap in


@dataclass(frozen=True)
class Bay:
    """The rack bay the bag sits in: its front centre on the shelf top (odom), yaw, inner width."""

    front_centre: tuple[float, float, float]
    yaw: float  # rad: the bay's +x points into the rack
    inner_width: float  # m between the walls' inner faces

    def lateral(self) -> np.ndarray:
        """The bay's +y in odom (towards its left wall, the robot's left)."""
        return np.array([-math.sin(self.yaw), math.cos(self.yaw), 0.0])

    def left_wall(self) -> tuple[np.ndarray, np.ndarray]:
        """A point on the left wall's inner face and the face's normal (into the bay)."""
        n = self.lateral()
        return np.asarray(self.front_centre, float) + n * self.inner_width / 2, -n


def nominal_cross_z(bag_half: Sequence[float]) -> float:
    """Where a crew member straps a bag: across its face at 30 % of its height (bag frame: from
    its centre), clear of its markers and below its front handle (a single CTB: the default)."""
    return NOMINAL_CROSS_SHARE * float(bag_half[2])


def cross_z_range(bag_half: Sequence[float]) -> tuple[float, float]:
    """Heights (bag frame) where the face band may cross: its housing stays on the face, below the handle."""
    hz = float(bag_half[2])
    lo = -hz + HOUSING_HALF[2] - HOUSING_ABOVE_BAND + 0.005
    hi = hz - HANDLE_CLEAR_TOP - HOUSING_HALF[2] - HOUSING_ABOVE_BAND
    return lo, hi


def _rot(quat_wxyz: Sequence[float]) -> Rotation:
    w, x, y, z = quat_wxyz
    return Rotation.from_quat([x, y, z, w])


def housing_pose(bag_pose: tuple[np.ndarray, np.ndarray], bag_half: Sequence[float],
                 spec: RestraintSpec = RestraintSpec()) -> tuple[np.ndarray, np.ndarray]:
    """The latched housing's pose in odom (position, quaternion wxyz): the bag's orientation."""
    pos, quat = bag_pose
    local = _housing_local(bag_half, spec)
    return np.asarray(pos, float) + _rot(quat).apply(local), np.asarray(quat, float)


def _housing_local(bag_half: Sequence[float], spec: RestraintSpec) -> np.ndarray:
    hx, hy, _ = bag_half
    return np.array([hx + HOUSING_OFF_FACE + HOUSING_HALF[0], hy - HOUSING_IN_FROM_EDGE,
                     spec.cross_z + HOUSING_ABOVE_BAND])


def _to_wall(origin: np.ndarray, direction: np.ndarray, wall: tuple[np.ndarray, np.ndarray]) -> float:
    """Distance along ``direction`` from ``origin`` to the wall's inner face."""
    point, normal = wall
    along = float(direction @ normal)
    if along >= -1e-6:
        raise ValueError("the strap does not run towards the bay's left wall (bag turned too far)")
    return float((point - origin) @ normal) / along


def strap_clear_travel(bag_pose: tuple[np.ndarray, np.ndarray], bag_half: Sequence[float], bay: Bay,
                       spec: RestraintSpec = RestraintSpec()) -> tuple[float, float]:
    """(clear, full): the strap's travel beyond which the housing is out of the bag's way (straight
    out of the bay), and the full travel, where the retractor stops it (``RETRACT_EXTRA`` more, room
    allowing: the housing stops short of the left wall)."""
    pos, quat = bag_pose
    rot = _rot(quat)
    n = bay.lateral()
    hx, hy, hz = bag_half
    corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    bag_left = float(max(rot.apply(corners) @ n)) + float(np.asarray(pos) @ n)
    h_pos, _ = housing_pose(bag_pose, bag_half, spec)
    u = rot.apply([0.0, -1.0, 0.0])  # the slide's direction, towards the retractor
    across = float(u @ n)
    hw = HOUSING_HALF[1] * abs(float(rot.apply([0, 1, 0]) @ n)) + HOUSING_HALF[0] * abs(float(rot.apply([1, 0, 0]) @ n))
    clear = (bag_left + CLEAR_MARGIN + hw - float(h_pos @ n)) / across
    room = _to_wall(h_pos, u, bay.left_wall()) - (hw + RETRACTOR_PROUD) / across
    if room < clear + WOUND_SLACK:
        raise ValueError(f"the bag sits too close to the bay's left wall for the retracted buckle to clear it "
                         f"({(clear + WOUND_SLACK - room) * 100:.1f} cm short)")
    return clear, min(clear + RETRACT_EXTRA, room)


def build_restraint(worldbody: ET.Element, equality: ET.Element, contact: ET.Element, tendon: ET.Element, *,
                    bag_pose: tuple[np.ndarray, np.ndarray], bag_half: Sequence[float], bay: Bay,
                    spec: RestraintSpec = RestraintSpec(), bag_geom: str = "ctb_box",
                    markers: Sequence[object] = (), marker_geom: Callable[[ET.Element, object], None] | None = None,
                    ) -> None:
    """Add the harness, its housing, button, catch, latch and visible straps to a world's MJCF.

    ``bag_pose`` is the bag's pose in odom (position, quaternion wxyz), ``bag_half`` its half
    extents (depth, width, height). ``marker_geom(body, spec)`` puts each of the housing's printed
    markers on it. Raises ValueError for a spec or a pose the harness cannot be built from."""
    spec.validate(bag_half)
    pos, quat = (np.asarray(v, float) for v in bag_pose)
    rot = _rot(quat)
    hx, hy, hz = bag_half
    _, full = strap_clear_travel((pos, quat), bag_half, bay, spec)
    h_local = _housing_local(bag_half, spec)
    u = rot.apply([0.0, -1.0, 0.0])
    to_wall = _to_wall(pos + rot.apply([hx, 0.0, spec.cross_z]), u, bay.left_wall()) + INTO_WALL

    strap = ET.SubElement(worldbody, "body", name="restraint_strap", pos=_f(*pos), quat=_f(*quat))
    retained = RETAINED_TENSION * spec.strap_tension_n
    stiffness = (spec.strap_tension_n - retained) / full
    ET.SubElement(strap, "joint", name="restraint_strap_slide", type="slide", axis="0 -1 0", range=_f(0.0, full),
                  stiffness=_f(stiffness), springref=_f(spec.strap_tension_n / stiffness),
                  damping=_f(RETRACTOR_DAMPING), armature="0.2")
    hidden = {"group": "3", "contype": "0", "conaffinity": "2", "rgba": "0.2 0.45 0.25 0.3"}
    y_free = h_local[1] - HOUSING_HALF[1]  # the face band leaves the housing's left side
    band_x = hx + BAND_GAP + BAND_HALF_T
    bands = {
        "strap_band": ((band_x, (y_free - to_wall) / 2, spec.cross_z), (BAND_HALF_T, (y_free + to_wall) / 2, BAND_HALF_H)),
        "strap_top_band": ((hx + sum(TOP_BAND_X) / 2, (hy - to_wall) / 2, hz + BAND_GAP + BAND_HALF_T),
                           ((TOP_BAND_X[1] - TOP_BAND_X[0]) / 2, (hy + to_wall) / 2, BAND_HALF_T)),
        "strap_wrap": ((0.0, -hy - BAND_GAP - WRAP_HALF_T, (WRAP_TOP - hz) / 2), (hx, WRAP_HALF_T, (WRAP_TOP + hz) / 2 - 0.005)),
    }
    for name, (p, size) in bands.items():
        ET.SubElement(strap, "geom", name=name, type="box", pos=_f(*p), size=_f(*size), mass="0.05", **hidden)
    # the retractor on the left wall, where the face band winds in
    retractor = np.array([hx, -to_wall + INTO_WALL - RETRACTOR_HALF[1] + RETRACTOR_PROUD, spec.cross_z])
    ET.SubElement(worldbody, "geom", name="strap_retractor", type="box", pos=_f(*(pos + rot.apply(retractor))),
                  quat=_f(*quat), size=_f(*RETRACTOR_HALF), rgba="0.3 0.3 0.32 1", contype="0", conaffinity="2")
    # the buckle's catch on the shelf beside the bag's right edge
    catch_local = np.array([0.0, hy + BAND_GAP + WRAP_HALF_T, (WRAP_TOP - hz) / 2])
    ET.SubElement(worldbody, "geom", name="buckle_catch", type="box", pos=_f(*(pos + rot.apply(catch_local))),
                  quat=_f(*quat), size=_f(hx, WRAP_HALF_T, (WRAP_TOP + hz) / 2 - 0.005), rgba="0.15 0.15 0.17 1",
                  contype="0", conaffinity="2")
    for name in (*bands, "buckle_catch"):
        ET.SubElement(contact, "pair", geom1=name, geom2=bag_geom, condim="3", friction=_f(BAND_FRICTION, BAND_FRICTION),
                      solref=BAND_SOLREF)

    housing = ET.SubElement(strap, "body", name="restraint", pos=_f(*h_local))
    ET.SubElement(housing, "geom", name="buckle_housing", type="box", size=_f(*HOUSING_HALF), mass="0.25",
                  rgba="0.15 0.15 0.17 1", friction="0.8 0.01 0.001", contype="1", conaffinity="3")
    if marker_geom is not None:
        for m in markers:
            marker_geom(housing, m)
    stiffness_b = spec.buckle_force_n / (RELEASE_TRAVEL + BUTTON_PRELOAD)
    button = ET.SubElement(housing, "body", name="buckle_button", pos=_f(HOUSING_HALF[0] + BUTTON_PROUD, 0, BUTTON_Z))
    # +x of the housing points out of its face: pressing moves the button along -x
    ET.SubElement(button, "joint", name="buckle_button_slide", type="slide", axis="-1 0 0",
                  range=_f(0.0, BUTTON_PROUD + 0.002), stiffness=_f(stiffness_b), springref=_f(-BUTTON_PRELOAD),
                  damping="25", armature="0.05", solreflimit="0.004 1")  # about critically damped
    # the body's origin is the button's front face; the cap reaches 8 mm into the housing
    ET.SubElement(button, "geom", name="buckle_button", type="cylinder", size=_f(BUTTON_R, 0.007),
                  pos="-0.007 0 0", quat=_f(*_quat_wxyz(Rotation.from_euler("y", 90, degrees=True))), mass="0.005",
                  rgba="0.85 0.1 0.1 1", friction="0.8 0.01 0.001", contype="1", conaffinity="3")
    ET.SubElement(equality, "joint", name="restraint_latch", joint1="restraint_strap_slide", polycoef="0 0 0 0 0",
                  solref="0.005 1")

    # the visible straps: from the retractor in the wall to the harness's free end
    for name, width in (("strap_band", 0.6 * BAND_HALF_H), ("strap_top_band", BAND_HALF_T)):
        p, size = bands[name]
        end = np.array([p[0], p[1] + size[1], p[2]])
        ET.SubElement(strap, "site", name=f"{name}_end", pos=_f(*end), size="0.002", group="4")
        wall = pos + rot.apply(end) + u * (end[1] + to_wall - INTO_WALL)
        ET.SubElement(worldbody, "site", name=f"{name}_retractor", pos=_f(*wall), size="0.002", group="4")
        t = ET.SubElement(tendon, "spatial", name=f"{name}_visual", width=_f(width), rgba=_STRAP_RGBA)
        ET.SubElement(t, "site", site=f"{name}_retractor")
        ET.SubElement(t, "site", site=f"{name}_end")


def _f(*vals: float) -> str:
    return " ".join(f"{v:.6g}" for v in vals)


def _quat_wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    return np.array([w, x, y, z])
