"""The room over a bag's handle, judged from its template against the map (what remove-ctb's flow
chooses by), and the geometry of the hook from below that makes room under a low top."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from flight.affordance.template import TemplateLibrary
from flight.geometry import pose_from, rotation_of
from flight.planning.world import load_map
from flight.robot.sim import model as robot_model
from flight.task_library import MISSION_FILE
from flight.task_library.headroom import levelled, region_blocked

ROOT = Path(__file__).resolve().parents[2]
BOXES = load_map(ROOT / "ops" / "map.yaml")
SLOT_X = 2.175  # a bag's nominal centre in its bay (odom x); the bay's front is at 1.85
SHELF_TOP = {"lower": 1.0, "upper": 1.83}
TEMPLATE_Z = {"single": 0.21, "half": 0.03}  # the template frame above the shelf (a half bag's by its handle)


def _mission_region() -> list:
    doc = yaml.safe_load(MISSION_FILE.read_text())
    return doc["children"]["headroom"]["params"]["region"]


def _bag(shelf: str, size: str, drawn_out: float = 0.0, yaw_deg: float = 0.0):
    return pose_from([SLOT_X - drawn_out, 0.0, SHELF_TOP[shelf] + TEMPLATE_Z[size]],
                     Rotation.from_euler("z", 180.0 + yaw_deg, degrees=True))


@pytest.mark.parametrize("shelf,size,drawn_out,yaw,blocked", [
    ("upper", "single", 0.0, 0.0, ["rack_top"]),
    ("upper", "single", 0.0, 8.0, ["rack_top"]),
    ("upper", "single", 0.15, 0.0, ["rack_top"]),  # drawn out, but the fingers still under the top
    ("upper", "single", 0.26, 0.0, []),
    ("upper", "half", 0.0, -8.0, []),
    ("lower", "single", 0.0, 8.0, []),
    ("lower", "half", 0.0, 0.0, []),
])
def test_the_hook_from_above_has_room_except_over_a_single_bag_deep_in_an_upper_bay(
        shelf: str, size: str, drawn_out: float, yaw: float, blocked: list[str]) -> None:
    assert region_blocked(_bag(shelf, size, drawn_out, yaw), _mission_region(), BOXES, 0.01) == blocked


def test_a_region_must_have_two_ordered_corners() -> None:
    with pytest.raises(ValueError, match="region must be"):
        region_blocked(_bag("upper", "single"), [[0.3, 0, 0], [0.1, 0.1, 0.1]], BOXES)


def _index_tip_in_palm() -> tuple[np.ndarray, np.ndarray]:
    """The straight index's tip centre and its base in the right palm site's frame, from the robot
    model (the fingers open)."""
    m = mujoco.MjModel.from_xml_string(robot_model.robot_mjcf())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    site = m.site("r_palm").id
    rot, origin = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]

    def in_palm(p: np.ndarray) -> np.ndarray:
        return rot.T @ (p - origin)

    ends = []
    for link in ("r_index0_geom", "r_index2_geom"):
        g = m.geom(link).id
        axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g][1]
        ends.append([in_palm(d.geom_xpos[g] + axis), in_palm(d.geom_xpos[g] - axis)])
    base = min(ends[0], key=lambda p: np.linalg.norm(p))
    tip = max(ends[1], key=lambda p: np.linalg.norm(p))
    return tip, base


def test_the_hook_from_below_puts_the_index_up_behind_the_bar_clear_of_face_bar_and_rack_top() -> None:
    wp = next(w for w in TemplateLibrary().get("ctb").waypoint_set("under_front_handle_right").waypoints
              if w.name == "grasp")
    tip_p, base_p = _index_tip_in_palm()
    rot = rotation_of(wp.pose)
    tip = np.asarray(wp.pose.position) + rot.apply(tip_p)
    base = np.asarray(wp.pose.position) + rot.apply(base_p)
    finger_r, bar = robot_model._FINGER_R, np.array([0.170, 0.230])  # the bar's axis (x, z), r 0.012
    face_x, bar_back_x = 0.125, 0.170 - 0.012
    assert face_x + finger_r < tip[0] < bar_back_x - finger_r  # in the gap behind the bar
    assert tip[2] > bar[1] - 0.012  # above the bar's bottom: closing curls it over the bar's back
    rack_top = 2.29 - (SHELF_TOP["upper"] + TEMPLATE_Z["single"])  # in the bag's frame
    assert tip[2] + finger_r + 0.01 <= rack_top + 1e-6  # the planner's clearance to the map
    # the straight finger (and its approach along itself) passes under the bar's front, 1.6 mm clear
    a, b = base[[0, 2]], tip[[0, 2]]
    t = np.clip(np.dot(bar - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    assert np.linalg.norm(a + t * (b - a) - bar) > 0.012 + finger_r + 0.001


def _draw_params() -> dict:
    return yaml.safe_load(MISSION_FILE.read_text())["children"]["draw_under"]["params"]


def test_a_bag_tipped_onto_its_front_edge_is_levelled_about_that_edge() -> None:
    edge = _draw_params()["rest_about"]
    upright = _bag("upper", "single", 0.2, 6.0)
    rot = rotation_of(upright)
    pivot = np.asarray(upright.position) + rot.apply(edge)
    # pulled by its top it tips forward (its top out of the bay) about its front bottom edge
    tip = Rotation.from_rotvec(rot.apply([0.0, 1.0, 0.0]) * np.radians(11.0))
    tipped = pose_from(pivot + tip.apply(np.asarray(upright.position) - pivot), tip * rot)
    assert tipped.position[2] > upright.position[2] + 0.01  # its centre rose
    back = levelled(tipped, edge)
    assert np.allclose(back.position, upright.position, atol=1e-9)
    assert (rotation_of(back) * rot.inv()).magnitude() < 1e-9


def test_the_draw_stops_where_the_check_after_it_finds_room_with_the_push_back_to_spare() -> None:
    """Judged tipped, the bag's top stands ~4 cm farther out than where it comes to rest: the
    draw judges it levelled, and stops where the check after it (its margin) still finds room
    once the step back in has pushed the bag back by the extra margin."""
    draw, region = _draw_params(), _mission_region()
    edge, margin = draw["rest_about"], draw["margin_m"] + draw["extra_margin_m"]
    out = next(d for d in np.arange(0.0, 0.4, 0.005) if not region_blocked(_bag("upper", "single", d), region, BOXES, margin))
    pushed_back = _bag("upper", "single", out - draw["extra_margin_m"] + 0.002)
    assert region_blocked(pushed_back, region, BOXES, draw["margin_m"]) == []
    upright = _bag("upper", "single", out - 0.04)
    rot = rotation_of(upright)
    pivot = np.asarray(upright.position) + rot.apply(edge)
    tip = Rotation.from_rotvec(rot.apply([0.0, 1.0, 0.0]) * np.radians(11.0))
    tipped = pose_from(pivot + tip.apply(np.asarray(upright.position) - pivot), tip * rot)
    assert region_blocked(tipped, region, BOXES, margin) == []  # tipped, it looks drawn far enough
    assert region_blocked(levelled(tipped, edge), region, BOXES, margin) == ["rack_top"]  # it is not
