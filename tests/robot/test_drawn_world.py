"""The world as a spec draws it, measured in the built world through the oracle: the bag where
its slot and shift say, the paper file's worlds varied, markers on their faces, the rack moved
against the map, the restraint's forces, sensor noise, and the judge's truth of a dropped bag."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from flight.robot.sim.oracle import WorldOracle
from flight.robot.sim.physics import Simulation
from flight.robot.sim.robot import MujocoRobot
from flight.robot.sim.restraint import RELEASE_FORCE, housing_pose
from flight.robot.sim.world import BAG_HALF, BAG_POSE, OPS_DIR, build_world
from flight.robot.sim.world_spec import BAG_SIZES, SLOTS, WorldSpec, world_from_dict
from shared.rack_map import RACK_ONE, load_rack_map
from flight.simhost import SimHost
from scenarios.judge import bag_tilt_deg, success_conditions
from scenarios.scenario_file import load_scenario, trial_world
from shared.clock import ManualClock

ROOT = Path(__file__).resolve().parents[2]


def _rig(world: dict | WorldSpec) -> tuple[Simulation, WorldOracle]:
    spec = world if isinstance(world, WorldSpec) else world_from_dict(world)
    sim = Simulation(build_world(spec=spec))
    return sim, WorldOracle(sim)


def _yaw(quat: np.ndarray) -> float:
    return float(Rotation.from_quat(np.roll(quat, -1)).as_euler("xyz")[2])


def test_the_default_world_is_the_nominal_one() -> None:
    sim, oracle = _rig(WorldSpec())
    bag = oracle.object_pose("ctb")
    assert np.allclose(bag.position, BAG_POSE[0]) and abs(abs(_yaw(bag.quaternion)) - math.pi) < 1e-9
    assert np.allclose(oracle.object_pose("restraint").position, housing_pose(BAG_POSE, BAG_HALF)[0])
    for box in load_rack_map(OPS_DIR / "map.yaml").boxes:  # both racks where the map has them
        assert np.allclose(sim.model.geom_pos[sim.world.geom(box.name)], box.position), box.name
    m = sim.model
    assert m.jnt_stiffness[sim.world.joint("buckle_button_slide")] * 0.006 == pytest.approx(RELEASE_FORCE)
    assert m.body_mass[sim.world.body("ctb")] == pytest.approx(1.8, abs=0.1)
    assert not any(hasattr(h, "after_capture") for h in sim.hooks)


@pytest.mark.parametrize("slot", [s for s, v in SLOTS.items() if v.rack == RACK_ONE] + ["rack2-upper-left"])
def test_a_bag_in_each_slot_is_built_where_the_spec_says(slot: str) -> None:
    size = "single" if "lower" in slot else "half"
    offset = {"dx_m": 0.01, "dy_m": -0.015, "yaw_deg": 0.8}  # each rack's, along its own layout's axes
    other = "rack2" if SLOTS[slot].rack == RACK_ONE else "rack"
    spec = {"bag": {"slot": slot, "size": size, "sideways_m": 0.03, "depth_m": -0.02, "yaw_deg": 6},
            "rack" if other == "rack2" else "rack2": offset, other: {"dx_m": -0.03}}
    sim, oracle = _rig(spec)
    sim.step(500, 0.0)  # settles on its shelf, does not fall through
    bag = oracle.object_pose("ctb")
    s = SLOTS[slot]
    yaw = math.radians(0.8)
    r = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    centre = np.array([2.28, 0.0])
    layout = r @ (np.array([2.175 - 0.02, s.y + 0.03]) - centre) + centre + [0.01, -0.015]
    pose = load_rack_map().racks[s.rack]  # the rack stands where the map has it, the offset on top
    xy = np.array(pose.apply([*layout, 0.0])[:2])
    assert np.allclose(bag.position[:2], xy, atol=2e-3), (bag.position, xy)
    assert bag.position[2] == pytest.approx(s.shelf_top + BAG_SIZES[size][2], abs=3e-3)
    assert math.degrees(_yaw(bag.quaternion)) % 360 == pytest.approx((180 + 6 + 0.8 + pose.yaw_deg) % 360, abs=0.3)
    assert abs(oracle.bag_displacement()) < 3e-3 and not oracle.bag_clear() and not oracle.bag_on_floor()
    assert oracle.bag_bay() == slot and oracle.bag_on_shelf(slot)
    # the restraint is fitted to the bag as it was put there
    housing = oracle.object_pose("restraint").position
    expected = housing_pose(sim.world.bag_start, BAG_SIZES[size], WorldSpec().restraint.builder_spec(BAG_SIZES[size]))[0]
    assert np.allclose(housing, expected, atol=3e-3), (housing, expected) and housing[2] > s.shelf_top


def test_over_six_seeds_of_the_paper_file_the_bag_moves_sideways() -> None:
    scenario = load_scenario(ROOT / "scenarios" / "remove-ctb-paper.yaml")
    ys = []
    for seed in scenario.seeds[:6]:
        sim, oracle = _rig(trial_world(scenario, seed))
        sim.step(200, 0.0)
        ys.append(float(oracle.object_pose("ctb").position[1]))
    assert float(np.std(ys)) >= 0.01, ys


def test_marker_errors_stay_in_the_face() -> None:
    nominal = _rig(WorldSpec())[1]
    sim, oracle = _rig({"markers": {"7": {"dx_m": 0.003, "dy_m": -0.002, "rot_deg": 2.0}}})
    before, after = nominal.marker_pose(7), oracle.marker_pose(7)
    r0 = Rotation.from_quat(np.roll(before.quaternion, -1))
    moved = r0.inv().apply(after.position - before.position)  # in the marker's own frame
    assert np.allclose(moved, [0.003, -0.002, 0.0], atol=1e-6)
    turn = r0.inv() * Rotation.from_quat(np.roll(after.quaternion, -1))
    assert np.allclose(turn.as_rotvec(), [0, 0, math.radians(2.0)], atol=1e-5)
    assert np.allclose(oracle.marker_pose(8).position, nominal.marker_pose(8).position)


def test_half_bag_markers_keep_their_place_relative_to_the_front_handle() -> None:
    sims = [_rig({"bag": {"size": size}}) for size in ("single", "half")]
    for sim, oracle in sims:
        handle = sim.data.geom_xpos[sim.world.geom("ctb_front_handle")]
        for mid in (7, 8):
            assert np.allclose(oracle.marker_pose(mid).position - handle,
                               sims[0][1].marker_pose(mid).position
                               - sims[0][0].data.geom_xpos[sims[0][0].world.geom("ctb_front_handle")], atol=1e-6)


def test_buckle_force_strap_tension_and_sensor_noise() -> None:
    sim, _ = _rig({"restraint": {"buckle_force_n": 22.0, "strap_tension_n": 18.0},
                   "sensing": {"pixel_noise": 4.0, "exposure_gain": 1.1, "blur_px": 1.0,
                               "encoder_noise_rad": 0.002, "odometry_noise_m": 0.004}})
    m = sim.model
    assert m.jnt_stiffness[sim.world.joint("buckle_button_slide")] * 0.006 == pytest.approx(22.0)
    strap = sim.world.joint("restraint_strap_slide")
    assert m.jnt_stiffness[strap] * m.qpos_spring[m.jnt_qposadr[strap]] == pytest.approx(18.0, rel=1e-4)
    clock = ManualClock()
    noisy, clean = MujocoRobot(sim, clock), MujocoRobot(Simulation(build_world()), clock)
    q = np.array([noisy.joint_state().position for _ in range(200)])
    std = q.std(axis=0)
    names = noisy.joint_names()
    assert 0.0015 < float(np.median(std[names.index("waist"):])) < 0.0025 and 0.003 < std[names.index("carriage_x")] < 0.005
    assert np.allclose(q.mean(axis=0), clean.joint_state().position, atol=1e-3)
    a, b = noisy.capture("head_left").image, clean.capture("head_left").image
    assert a.shape == b.shape and 2.0 < float(np.abs(a.astype(float) - b).mean()) < 40.0


def test_a_dropped_bag_is_in_the_truth_and_fails_the_judge(tmp_path: Path) -> None:
    host = SimHost(tmp_path, ManualClock())
    try:
        truth = host.truth()
        assert not truth["bag_held"] and not truth["bag_dropped"] and not truth["bag_clear"]
        adr = host.sim.model.jnt_qposadr[host.sim.world.joint("ctb_free")]
        host.sim.data.qpos[adr:adr + 3] = [1.2, 0.0, 0.3]  # out of the rack, falling to the floor
        host.sim.step(1500, 0.0)
        truth = host.truth()
        assert truth["bag_on_floor"] and truth["bag_dropped"] and truth["bag_clear"] and not truth["bag_held"]
        released = {**truth, "strap_released": True}
        assert success_conditions(released) == "the bag was dropped: it is on the floor"
    finally:
        host.close()


def test_a_bag_that_tilts_after_its_last_other_change_is_written_to_the_truth(tmp_path: Path) -> None:
    # the judge reads a stowed bag's tilt from truth.json: a bag let go that comes to rest on its
    # back, in the same bay, touching the same shelf, must not leave its mid-fall pose there
    host = SimHost(tmp_path, ManualClock())
    try:
        before = json.loads((tmp_path / "truth.json").read_text())
        adr = host.sim.model.jnt_qposadr[host.sim.world.joint("ctb_free")]
        qpos = host.sim.data.qpos
        now = Rotation.from_quat(np.roll(qpos[adr + 3:adr + 7], -1))
        centre = qpos[adr:adr + 3].copy()
        # rolled 4 deg about its bottom's left edge (its right side up), pressed 1 mm into the
        # shelf: as far out of its bay as it was, in the same bay, on the same shelf
        edge = centre + now.apply([0.0, -BAG_HALF[1], -BAG_HALF[2] - 0.001])
        lift = Rotation.from_rotvec(now.apply([np.radians(4.0), 0.0, 0.0]))
        qpos[adr:adr + 3] = edge + lift.apply(centre - edge)
        qpos[adr + 3:adr + 7] = np.roll((lift * now).as_quat(), 1)  # w first
        mujoco.mj_forward(host.sim.model, host.sim.data)
        truth = host.truth()
        assert all(truth[k] == before[k] for k in ("bag_bay", "bag_on_shelf", "bag_in_hand", "bag_clear"))
        assert round(truth["bag_out_m"], 2) == round(before["bag_out_m"], 2)
        host.write_truth()
        written = json.loads((tmp_path / "truth.json").read_text())
        assert bag_tilt_deg(written) == pytest.approx(4.0, abs=0.5), written["objects"]["ctb"]
    finally:
        host.close()


def test_a_bag_fallen_onto_the_robots_platform_is_dropped_though_not_on_the_floor(tmp_path: Path) -> None:
    host = SimHost(tmp_path, ManualClock())
    try:
        adr = host.sim.model.jnt_qposadr[host.sim.world.joint("ctb_free")]
        host.sim.data.qpos[adr:adr + 3] = [0.2, 0.0, 0.4]  # over the carriage's platform, in front of its column
        host.sim.step(1500, 0.0)
        truth = host.truth()
        assert truth["bag_on_robot"] and not truth["bag_on_floor"] and not truth["bag_in_hand"], truth
        assert truth["bag_dropped"] and not truth["bag_held"]
        assert success_conditions({**truth, "strap_released": True}) == \
            "the bag was dropped: it lies on the robot, out of its hand"
    finally:
        host.close()


@pytest.mark.parametrize("kind", ["single", "box"])
def test_a_released_strap_retracts_past_whatever_stands_in_the_neighbour_bay(kind: str) -> None:
    sim, oracle = _rig({"others": {"lower-left": kind, "lower-right": kind, "upper-middle": kind},
                        "bag": {"yaw_deg": 2, "depth_m": 0.03}})  # the band behind the neighbours' fronts
    sim.data.eq_active[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_EQUALITY, "restraint_latch")] = 0
    sim.step(3000, 0.0)
    assert oracle.strap_released(), oracle.strap_travel()


def test_clear_of_the_rack_is_judged_against_the_true_rack() -> None:
    sim, oracle = _rig({"rack": {"dx_m": 0.05}})  # the true rack 5 cm deeper than the map says
    adr = sim.model.jnt_qposadr[sim.world.joint("ctb_free")]
    for rear, clear in ((1.72, True), (1.745, False)):  # the true ledge ends at 1.75, the map's at 1.70
        sim.data.qpos[adr:adr + 3] = [rear - 0.125, 0.0, 1.3]
        assert oracle.bag_clear() is clear, rear



@pytest.mark.parametrize("slot", ["upper-left", "upper-middle"])
def test_a_single_bag_in_an_upper_bay_stands_free_of_the_rack_top(slot: str) -> None:
    """The bay holds the bag with its front handle: nothing presses it down onto its shelf (a
    handle touching the rack's top clamped the bag with ~600 N, so no pull could draw it)."""
    sim, _ = _rig({"bag": {"slot": slot, "size": "single"}})
    sim.step(250, 0.0)  # 0.5 s of settling
    m, d = sim.model, sim.data
    top = m.geom("rack_top").id
    touching = [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon] if top in (c.geom1, c.geom2)]
    assert touching == []
