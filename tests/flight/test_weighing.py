"""Weighing a bag in its bay before the pull (`heft_bag`): on the simulated robot, the slide
rises by centimetres until a rise adds no weight, the bag hanging on its back edge is weighed by
the moments about that edge, whatever its friction, and the slide ends back where the wrist bore
what it did at the start; a load far over any bag's stops the rise. The statics on a box whose
wrench is known: the edge where the box is seen, the weight whatever the hook pulls sideways."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import flight.task_library  # noqa: F401  (registers the robot's library Tasks)
from flight.robot.interface import Wrench
from flight.geometry import pose_from, rotation_of, tilt_deg
from flight.robot.interface import Pose
from flight.robot.joints import CARRIAGE_JOINTS
from flight.robot.sim.world_spec import BagSpec, WorldSpec
from flight.slots import load_slots
from flight.task_library.memory import Weighing
from flight.task_library.weighing import RestingEdge, weight_on_edge
from tests.flight.task_rig import HOOK_STEPS, TaskRig, payload, rig_at_rack
from tests.planning.flight_world import PlanningWorldFixture

Z = CARRIAGE_JOINTS[2]
HEFT = ("heft", "heft_bag", {"side": "right", "slot": "lower-middle"})
ENDS = {"light": "succeeded", "heavy": "failed"}


def _hooked(mass_kg: float, friction: float) -> tuple[TaskRig, float, Pose]:
    """A bag of ``mass_kg`` on its shelf, its strap released and its front handle hooked by the
    mission's own steps: the rig, the slide's height then and the bag's place before the hook
    (closing, the hook draws the handle up into the palm: the bag's front rises)."""
    rig = rig_at_rack(WorldSpec(bag=BagSpec(mass_kg=mass_kg, friction=friction)))
    world = rig.world
    lay = world.oracle.object_pose("ctb")
    outcome, events = rig.run(*HOOK_STEPS)
    assert outcome == "succeeded", events
    return rig, world.robot.joint_state().get(Z), lay


@pytest.mark.parametrize("mass_kg, friction, verdict", [(3.0, 0.15, "light"), (7.5, 0.37, "light"),
                                                        (11.7, 0.25, "heavy")])
def test_a_hooked_bag_is_weighed_in_its_bay_whatever_its_friction(mass_kg: float, friction: float,
                                                                   verdict: str) -> None:
    """Hung on its back edge, a rough 7.5 kg bag puts ~0.63 of its weight on the hand (more than
    half of 9 kg's): the moments about the edge still weigh it (within 7 %: the released buckle's
    catch rests on the bag's top, ~3 N)."""
    rig, z0, lay = _hooked(mass_kg, friction)
    outcome, events = rig.run(HEFT, max_s=120.0, ends=ENDS)
    end = payload(events, "heft", verdict)
    assert outcome == ENDS[verdict], events
    assert end["seen_anew"] and end["weight_n"] == pytest.approx(mass_kg * 9.81, rel=0.07), end
    assert rig.memory.weighing("ctb") == Weighing(end["weight_n"], end["load_n"])  # what the two-hand take reads
    assert end["tilt_deg"] > 0.5, end  # weighed hanging, its front off the shelf
    # back down until the hand bears what it bore at the start: the bag lies on its shelf as it lay,
    # nearer the hand (the hook drew it 4-6 cm, and raised, its back slid towards the hand)
    bag = rig.world.oracle.object_pose("ctb")
    assert abs(bag.position[2] - lay.position[2]) < 0.005
    assert abs(tilt_deg(bag.quaternion) - tilt_deg(lay.quaternion)) < 2.0
    assert np.linalg.norm(np.asarray(bag.position) - lay.position) < 0.08
    assert rig.world.robot.joint_state().get(Z) < z0 + end["risen_mm"] / 1e3


def test_a_bag_not_seen_hanging_is_weighed_where_it_was_last_seen_and_set_down() -> None:
    """A hand over a half CTB's markers: the heft weighs by the template as the grasp saw it (its
    edge further back than the bag's, which slid towards the hand: heavier than it is) and still
    lowers the bag onto its shelf."""
    mass_kg = 7.0
    rig, z0, lay = _hooked(mass_kg, 0.3)
    outcome, events = rig.run(HEFT, max_s=120.0, ends=ENDS, unseen=("ctb",))
    end = payload(events, "heft", "heavy" if outcome == "failed" else "light")
    assert not end["seen_anew"] and end["weight_n"] > mass_kg * 9.81 * 1.05, end
    assert rig.world.robot.joint_state().get(Z) < z0 + end["risen_mm"] / 1e3
    assert abs(rig.world.oracle.object_pose("ctb").position[2] - lay.position[2]) < 0.005


def _loaded(load_at: Callable[[float], float]) -> tuple[TaskRig, float]:
    """The hand at the rack; its wrist carries ``load_at(risen)`` N more than it reads, ``risen``
    the metres the slide stands over where it stood at the start. The rig and that height."""
    f = PlanningWorldFixture()
    f.go_to_station("rack_front")
    f.place_from_truth("ctb")
    rig = TaskRig(f)
    rig.services.slots.update(load_slots())
    robot = f.robot
    real, z0 = robot.wrist_wrench, robot.joint_state().get(Z)

    def loaded(side: str) -> Wrench:
        w = real(side)
        return Wrench(np.asarray(w.force) + [0.0, 0.0, load_at(robot.joint_state().get(Z) - z0)], w.torque, w.stamp)

    robot.wrist_wrench = loaded  # type: ignore[method-assign]
    return rig, z0


def test_a_load_far_over_any_bags_stops_the_heft() -> None:
    rig, z0 = _loaded(lambda risen: 400.0 if risen > 0.005 else 0.0)  # caught under the shelf above
    outcome, events = rig.run(HEFT, max_s=60.0, ends=ENDS)
    assert outcome == "failed", events
    assert payload(events, "heft", "failed")["reason"] == "unexpected_force"
    assert rig.world.robot.joint_state().get(Z) - z0 < 0.02


# ---- the weighing's statics, on a box whose wrench is known

HALF = (0.125, 0.25, 0.21)  # a single CTB's half extents
SHELF_Z = 0.8


def _tilted_box(tilt_deg: float, yaw_deg: float = 20.0) -> tuple[Pose, np.ndarray]:
    """A box whose back bottom edge stands at (1, 2, SHELF_Z), turned front up by ``tilt_deg``
    about it (and by ``yaw_deg`` about z): its pose, and its middle."""
    rot = Rotation.from_euler("ZY", [yaw_deg, -tilt_deg], degrees=True)  # turned about its own y
    edge = np.array([1.0, 2.0, SHELF_Z])
    centre = edge + rot.apply([HALF[0], 0.0, HALF[2]])
    return pose_from(centre, rot), centre


@pytest.mark.parametrize("tilt_deg", [0.0, 3.0, 8.0])
def test_a_box_seen_turned_on_its_shelf_rests_on_its_back_bottom_edge(tilt_deg: float) -> None:
    pose, centre = _tilted_box(tilt_deg)
    edge = RestingEdge.of(pose, HALF, np.zeros(3), SHELF_Z)
    assert edge.point == pytest.approx([1.0, 2.0, SHELF_Z], abs=1e-9)
    assert edge.tilt == pytest.approx(np.radians(tilt_deg))
    t = np.radians(tilt_deg)
    assert edge.lever == pytest.approx(HALF[0] * np.cos(t) - HALF[2] * np.sin(t))
    # a smaller bag under the same template (its frame by the handle, the box reaching below the
    # shelf): the shelf, not the template's box, is where it stands
    low = pose_from(np.asarray(pose.position) - [0.0, 0.0, 0.1], rotation_of(pose))
    short = RestingEdge.of(low, HALF, np.zeros(3), SHELF_Z)
    assert short.point[2] == pytest.approx(SHELF_Z)
    if tilt_deg > 0:  # its middle lower, less turned back over the edge
        assert short.lever > edge.lever
    else:
        assert short.lever == pytest.approx(edge.lever)


@pytest.mark.parametrize("sideways_n", [-30.0, 0.0, 12.0, 40.0])
def test_the_weight_told_by_the_moments_about_the_edge_whatever_the_hook_pulls_sideways(sideways_n: float) -> None:
    """The hand holds the handle; the shelf's friction at the edge takes whatever it pulls along
    the shelf: the hand's vertical force changes with that pull, its moment about the edge does not."""
    mass_kg, tilt = 7.6, 4.0
    pose, centre = _tilted_box(tilt)
    edge = RestingEdge.of(pose, HALF, np.zeros(3), SHELF_Z)
    handle = np.asarray(pose.position) + rotation_of(pose).apply([0.170, 0.0, 0.23])
    out = np.array([np.cos(np.radians(20.0)), np.sin(np.radians(20.0)), 0.0])
    # the vertical force that balances the weight's moment about the edge, given the pull along out
    r, w = handle - edge.point, mass_kg * 9.81
    vertical = (w * edge.lever + sideways_n * r[2]) / (r @ out)
    force = sideways_n * out + np.array([0.0, 0.0, vertical])
    sensor = handle + np.array([0.05, -0.1, 0.12])  # the wrist, off the handle: the torque about it
    torque = np.cross(handle - sensor, force)
    assert weight_on_edge(force, torque, sensor, edge) == pytest.approx(w, rel=1e-9)
