"""The latched strap holds the bag against hard pulls at its handles; released, it holds nothing.

Pulls are forces on the bag (``xfrc_applied`` at the handle's point, no hand); the bag's motion is
read from the oracle."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from flight.robot.sim import model as robot_model
from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.restraint import Bay, RestraintSpec, build_restraint, housing_pose
from flight.robot.sim.world import BAG_HALF, BAG_POSE, World, build_world
from flight.simhost import _STATE_SPEC as STATE_SPEC
from scenarios.bench._restraint_hold import (
    DIRECTIONS,
    MAX_MOVE_M,
    MAX_TURN_DEG,
    handles,
    pull,
    release,
    released_hold,
    start_force,
)

HOLD_N = 150.0


def _rig(world: World) -> tuple[Simulation, WorldOracle]:
    sim = Simulation(world)
    sim.step(250, 0.0)
    return sim, WorldOracle(sim)


@pytest.mark.parametrize("handle", ["front", "side_r", "side_l", "face"])
def test_latched_strap_holds_150_newtons_at_each_handle_in_every_outward_direction(handle: str) -> None:
    world = build_world()
    point = handles(world)[handle]
    for direction, vec in DIRECTIONS.items():
        sim, oracle = _rig(world)
        moved, turned = pull(sim, oracle, point, np.asarray(vec), HOLD_N)
        assert moved < MAX_MOVE_M and turned < MAX_TURN_DEG, (handle, direction, moved, turned)
        assert oracle.strap_latched()
        sim.close()


def test_released_strap_holds_less_than_five_newtons() -> None:
    assert released_hold() < 5.0


def test_released_bag_slides_out_under_a_small_pull() -> None:
    sim, oracle = _rig(build_world())
    release(sim)
    assert oracle.strap_released()
    assert start_force(sim, oracle, limit_n=10.0) < 10.0
    # and the retracted buckle is out of the way of the bag pulled straight out
    sim2, oracle2 = _rig(build_world())
    release(sim2)
    moved, _ = pull(sim2, oracle2, handles(sim2.world)["front"], np.array([1.0, 0.0, 0.0]), 15.0, hold_s=2.0)
    assert oracle2.bag_displacement() > 0.2, moved
    sim.close()
    sim2.close()


# ---------------------------------------------------------------- any bag pose in any bay
BAY = Bay(front_centre=(1.85, 0.87, 1.0), yaw=0.0, inner_width=0.84)


def _shelf_world(shift_y: float, deep: float, yaw_deg: float, half: tuple[float, float, float] = BAG_HALF,
                 spec: RestraintSpec = RestraintSpec()) -> World:
    """A shelf, its bay's walls, a bag (turned and shifted in the bay) and its restraint: no robot."""
    root = ET.Element("mujoco", model="restraint_rig")
    root.extend(robot_model.compiler_and_options())
    world = ET.SubElement(root, "worldbody")
    f = lambda *v: " ".join(f"{x:.6g}" for x in v)  # noqa: E731
    cx, cy, cz = BAY.front_centre
    ET.SubElement(world, "geom", name="shelf", type="box", size=f(0.5, 0.5, 0.015), pos=f(cx + 0.43, cy, cz - 0.015),
                  contype="1", conaffinity="3", friction="0.15 0.01 0.001")
    for side in (-1, 1):
        ET.SubElement(world, "geom", type="box", size=f(0.43, 0.015, 0.4),
                      pos=f(cx + 0.43, cy + side * (BAY.inner_width / 2 + 0.015), cz + 0.4), contype="1", conaffinity="3")
    rot = Rotation.from_euler("z", 180 + yaw_deg, degrees=True)
    pos = np.array([cx + 0.325 + deep, cy + shift_y, cz + half[2]])
    x, y, z, w = rot.as_quat()
    quat = np.array([w, x, y, z])
    bag = ET.SubElement(world, "body", name="ctb", pos=f(*pos), quat=f(*quat))
    ET.SubElement(bag, "freejoint", name="ctb_free")
    ET.SubElement(bag, "geom", name="ctb_box", type="box", size=f(*half), mass="1.8", friction="0.2 0.01 0.001",
                  contype="1", conaffinity="3")
    build_restraint(world, ET.SubElement(root, "equality"), ET.SubElement(root, "contact"),
                    ET.SubElement(root, "tendon"), bag_pose=(pos, quat), bag_half=half, bay=BAY, spec=spec)
    ET.SubElement(ET.SubElement(root, "keyframe"), "key", name="home", qpos=f(*pos, *quat, 0.0, 0.0))
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    return World(model, "", {}, {})


@pytest.mark.parametrize("shift_y,deep,yaw_deg", [(0.05, 0.03, 8.0), (-0.05, -0.03, -8.0)])
def test_a_shifted_and_turned_bag_is_held_at_its_corners(shift_y: float, deep: float, yaw_deg: float) -> None:
    hx, hy, hz = BAG_HALF
    world = _shelf_world(shift_y, deep, yaw_deg)
    pulls = [([hx, y, z], (1.0, 0.0, 0.0)) for y in (hy, -hy) for z in (hz, -hz + 0.02)]
    pulls += [([hx, y, hz], (1.0, 0.0, 1.0)) for y in (hy, -hy)]
    for point, vec in pulls:
        sim, oracle = _rig(world)
        moved, turned = pull(sim, oracle, np.asarray(point), np.asarray(vec), HOLD_N)
        assert moved < MAX_MOVE_M and turned < MAX_TURN_DEG, (point, vec, moved, turned)
        sim.close()


def test_a_half_ctb_is_held_and_released() -> None:
    half = (0.125, 0.215, 0.12)
    spec = RestraintSpec(cross_z=-0.05)
    sim, oracle = _rig(_shelf_world(0.0, 0.0, 0.0, half, spec))
    moved, turned = pull(sim, oracle, np.array([0.125, 0.0, 0.12]), np.array([1.0, 0.0, 0.5]), HOLD_N)
    assert moved < MAX_MOVE_M and turned < MAX_TURN_DEG
    release(sim)
    assert oracle.strap_released()
    assert start_force(sim, oracle, limit_n=10.0) < 10.0


def test_the_retracted_buckle_clears_a_shifted_bag_s_way() -> None:
    sim, oracle = _rig(_shelf_world(0.05, 0.0, 8.0))
    release(sim)
    assert oracle.strap_released()
    sim.sync_kinematics()
    bag, housing = sim.world.geom("ctb_box"), sim.world.geom("buckle_housing")
    half_bag = np.abs(sim.data.geom_xmat[bag].reshape(3, 3)) @ sim.model.geom_size[bag]
    half_h = np.abs(sim.data.geom_xmat[housing].reshape(3, 3)) @ sim.model.geom_size[housing]
    # straight out of the bay (-x): the bag's sideways extent and the housing's do not overlap
    assert sim.data.geom_xpos[housing][1] - half_h[1] > sim.data.geom_xpos[bag][1] + half_bag[1]


def test_the_housing_sits_where_housing_pose_says() -> None:
    sim, oracle = _rig(build_world())
    expected, _ = housing_pose(BAG_POSE, BAG_HALF)
    assert np.linalg.norm(oracle.object_pose("restraint").position - expected) < 1e-3


@pytest.mark.parametrize("spec,field", [
    (RestraintSpec(buckle_force_n=-5.0), "buckle_force_n"),
    (RestraintSpec(strap_tension_n=0.0), "strap_tension_n"),
    (RestraintSpec(cross_z=0.25), "cross_z"),
    (RestraintSpec(cross_z=-0.3), "cross_z"),
])
def test_a_bad_spec_is_refused_naming_the_field_and_range(spec: RestraintSpec, field: str) -> None:
    with pytest.raises(ValueError, match=rf"RestraintSpec\.{field} must be in \["):
        spec.validate(BAG_HALF)
    with pytest.raises(ValueError, match=field):
        _shelf_world(0.0, 0.0, 0.0, spec=spec)


def test_a_bag_too_close_to_the_retractor_wall_is_refused() -> None:
    with pytest.raises(ValueError, match="too close to the bay's left wall"):
        _shelf_world(0.12, 0.0, 0.0)  # the retractor is on the bay's left (odom +y)


def test_the_latch_state_survives_a_saved_and_restored_state() -> None:
    sim, oracle = _rig(build_world())
    release(sim, settle_s=0.2)
    state = np.empty(mujoco.mj_stateSize(sim.model, STATE_SPEC))
    mujoco.mj_getState(sim.model, sim.data, state, STATE_SPEC)
    fresh = Simulation(build_world())
    mujoco.mj_setState(fresh.model, fresh.data, state, STATE_SPEC)
    mujoco.mj_forward(fresh.model, fresh.data)
    restored = WorldOracle(fresh)
    assert not restored.strap_latched() and restored.strap_travel() == pytest.approx(oracle.strap_travel())
    fresh.step(int(2.0 / fresh.model.opt.timestep), 0.0)
    assert restored.strap_released()


def test_the_buckle_template_matches_the_built_housing_and_face_band() -> None:
    """The planner avoids the template's shapes: they must be where the world put the geoms."""
    template = yaml.safe_load((Path(__file__).resolve().parents[2] / "flight/affordance/library/restraint_buckle.yaml")
                              .read_text())
    shapes = {c["name"]: c for c in template["collision"]}
    sim, _ = _rig(build_world())
    m, d = sim.model, sim.data
    sim.sync_kinematics()
    h = m.body("restraint").id
    r_h = d.xmat[h].reshape(3, 3)
    for shape, geom in (("housing", "buckle_housing"), ("strap", "strap_band")):
        g = m.geom(geom).id
        assert np.allclose(2 * m.geom_size[g], shapes[shape]["extents"], atol=1e-3), shape
        local = r_h.T @ (d.geom_xpos[g] - d.xpos[h])
        assert np.allclose(local, shapes[shape].get("position", [0, 0, 0]), atol=1e-3), (shape, local)
    sim.close()
