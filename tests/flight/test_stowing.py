"""The stow Tasks' logic without the robot: the stow and transfer Blocks check against the
flight's library, the base is placed so the hand (not the base) lands at the slot's place, and
the seated check by looking (perception's filtered poses on the bus) accepts a bag resting in
its bay and refuses one out of it, tilted, sliding, or not seen."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flight.geometry import pose_from
from flight.perception.messages import ObjectPose, object_pose_topic
from flight.robot.joints import CARRIAGE_JOINTS
from flight.slots import load_slots
from flight.task_library import STOW_FILE, TRANSFER_FILE
from flight.task_library.memory import StepMemory
from flight.task_library.services import Services
from flight.task_library.standing import heading_of
from flight.task_library.stowing import across_slot, base_for_hand
from flight.taskforce import REGISTRY, BlockSpec, Engine, build
from flight.taskforce.manifest import library_manifest
from flight.topics import TopicBus
from shared.clock import ManualClock
from shared.procedure import check_procedure, parse_procedure

OPS = Path(__file__).resolve().parents[2] / "ops"
SLOTS = load_slots(OPS / "map.yaml")
SEATED = [2.20, -0.87, 1.21]  # a single bag resting in lower-right's bay, 0.35 m in (its template frame)


@pytest.mark.parametrize("path", [STOW_FILE, TRANSFER_FILE])
def test_the_stow_and_transfer_blocks_check_against_the_library(path: Path) -> None:
    doc = parse_procedure(path.read_text(), path.name, path.stem)
    assert check_procedure(doc, library_manifest(REGISTRY)) == []
    spec = REGISTRY.lookup(path.stem)
    assert isinstance(spec, BlockSpec)
    root = build(spec, path.stem, REGISTRY, {"slot": "lower-left"} if path == STOW_FILE else {"from": "lower-left",
                                                                                             "to": "upper-right"})
    # the slot the command names reaches the carry and the seated check
    carries = [el for el in root.walk() if el.name == "execute" and el.parent.name == "carry_to_slot"]
    seated = [el for el in root.walk() if el.name == "check" and el.parent.name == "seated"]
    want = "lower-left" if path == STOW_FILE else "upper-right"
    assert [el.p["slot"] for el in carries + seated] == [want, want]


@pytest.mark.parametrize(("base", "hand", "slot"), [
    ((0.55, 0.25, 0.0), (1.40, 0.0), "lower-right"),
    ((1.0, -0.3, 0.3), (1.7, 0.2), "upper-left"),
])
def test_the_base_is_placed_so_the_hand_lands_at_the_slot_place(base, hand, slot) -> None:
    pose = SLOTS[slot]
    goal = base_for_hand(pose, [0.45, 0.05], base, hand)
    x_name, y_name, _, yaw_name = CARRIAGE_JOINTS
    x, y, yaw = goal[x_name], goal[y_name], goal[yaw_name]
    assert math.isclose(math.remainder(yaw - math.pi - math.radians(180.0), 2 * math.pi), 0.0, abs_tol=1e-9)  # faces the rack
    # the hand keeps its place on the base: where it lands once the base stands at the goal
    c, s = math.cos(base[2]), math.sin(base[2])
    local = (c * (hand[0] - base[0]) + s * (hand[1] - base[1]), -s * (hand[0] - base[0]) + c * (hand[1] - base[1]))
    landed = (x + math.cos(yaw) * local[0] - math.sin(yaw) * local[1], y + math.sin(yaw) * local[0] + math.cos(yaw) * local[1])
    # 0.45 m out of the bay's front (the slot frame's +x points out of the rack: -x odom), 5 cm to its +y
    want = Rotation.from_quat(np.roll(pose.quaternion, -1)).apply([0.45, 0.05, 0.0])[:2] + pose.position[:2]
    assert np.allclose(landed, want, atol=1e-9), (landed, want)


@pytest.mark.parametrize("slot", ["lower-right", "upper-left"])
def test_a_push_along_the_bay_keeps_the_hand_where_it_is_across_the_slot(slot) -> None:
    # the push's place: the palm 0.02 m into the bay, as far across it as the bag's face it
    # touches, the base keeping its heading (turned 0.05 rad with the bag it stood by)
    pose, base, hand = SLOTS[slot], (1.2, -0.6, 0.05), (1.75, -0.81 if slot == "lower-right" else 0.93)
    goal = base_for_hand(pose, [-0.02, across_slot(pose, [*hand, 0.0])], base, hand,
                         math.degrees(base[2] - heading_of(pose)))
    x_name, y_name, _, yaw_name = CARRIAGE_JOINTS
    assert math.remainder(goal[yaw_name] - base[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    c, s = math.cos(base[2]), math.sin(base[2])
    local = (c * (hand[0] - base[0]) + s * (hand[1] - base[1]), -s * (hand[0] - base[0]) + c * (hand[1] - base[1]))
    yaw = goal[yaw_name]
    landed = [goal[x_name] + math.cos(yaw) * local[0] - math.sin(yaw) * local[1],
              goal[y_name] + math.sin(yaw) * local[0] + math.cos(yaw) * local[1], 0.0]
    assert across_slot(pose, landed) == pytest.approx(across_slot(pose, [*hand, 0.0]), abs=1e-9)
    inward = Rotation.from_quat(np.roll(pose.quaternion, -1)).inv().apply(np.asarray(landed) - pose.position)[0]
    assert inward == pytest.approx(-0.02, abs=1e-9)


def _seated(slot: str, seen: Callable[[float], tuple[list[float], float, float]] | None,
            check: str = "verify_seated") -> tuple[str | None, dict]:
    """Run ``check`` (verify_seated, or check_depth: its shallow and unseen ends are the rig's failure) on
    ``slot`` while ``seen(t)`` gives the bag's estimate (position, yaw deg, tilt deg about its y
    axis) each tick; None: nothing seen. The rig's outcome and the check's end payload (its
    event's name as ``end``)."""
    clock, bus = ManualClock(), TopicBus()
    services = Services(None, clock, bus, None, None, None, {}, SLOTS)  # type: ignore[arg-type]
    spec = BlockSpec("rig")
    spec.add("check", check, slot=slot, settle_s=0.5, observe_s=2.0)
    ok, others = ("done", ["failed"]) if check == "verify_seated" else ("deep", ["shallow", "unseen"])
    spec.connect("self.start", "check.start").connect(f"check.{ok}", "self.succeeded")
    for other in others:
        spec.connect(f"check.{other}", "self.failed")
    engine = Engine(build(spec, "rig", REGISTRY), clock, services=services, memory=StepMemory())
    events: list = []
    engine.on_event(events.append)
    rng = np.random.default_rng(5)
    engine.start()
    while not engine.finished and clock.now() < 10.0:
        if seen is not None:
            position, yaw, tilt = seen(clock.now())
            rot = Rotation.from_euler("zy", [yaw, tilt], degrees=True)
            p = np.asarray(position) + rng.uniform(-0.001, 0.001, 3)
            bus.publish(object_pose_topic("ctb"), ObjectPose("ctb", pose_from(p, rot), clock.now(), 8))
        engine.tick()
        clock.advance(0.05)
    [end] = [e for e in events if e.source == "rig.check" and e.name in ("done", "failed", "deep", "shallow", "unseen")]
    return engine.outcome, {**end.payload, "end": end.name}


def test_a_bag_resting_in_its_bay_is_seated() -> None:
    outcome, figures = _seated("lower-right", lambda t: (SEATED, 178.0, 1.0))
    assert outcome == "succeeded", figures
    assert math.isclose(figures["depth_m"], 0.35, abs_tol=0.002) and abs(figures["sideways_m"]) < 0.002, figures
    assert math.isclose(figures["height_m"], 0.21, abs_tol=0.002) and figures["drift_mm"] < 2.0, figures


@pytest.mark.parametrize(("slot", "seen", "words"), [
    ("lower-middle", lambda t: (SEATED, 180.0, 0.0), "off the bay's middle"),  # in the next bay
    ("lower-right", lambda t: ([1.95, -0.87, 1.21], 180.0, 0.0), "into the bay"),  # on the ledge, half out
    ("lower-right", lambda t: ([2.2, -0.87, 1.3], 180.0, 25.0), "tilted"),  # propped on something
    ("lower-right", lambda t: (SEATED, 150.0, 0.0), "turned"),  # 30 deg: more than a bay holds
    # sliding out of the bay after the hand let go: 1.5 cm/s over the 2 s look
    ("lower-right", lambda t: ([2.2 - 0.015 * t, -0.87, 1.21], 180.0, 0.0), "not retained"),
    ("lower-right", None, "seen 0 times"),
])
def test_a_bag_out_of_its_bay_tilted_sliding_or_unseen_is_not_seated(slot, seen, words) -> None:
    outcome, figures = _seated(slot, seen)
    assert outcome == "failed" and words in figures["detail"], figures


@pytest.mark.parametrize(("seen", "end"), [
    (lambda t: (SEATED, 178.0, 1.0), "deep"),  # 0.35 m in: nothing to push
    (lambda t: ([1.95, -0.87, 1.21], 181.0, 0.5), "shallow"),  # flat and square, its centre 0.10 m in
    (lambda t: ([1.95, -0.87, 1.3], 180.0, 25.0), "deep"),  # propped on its corner: no push seats it
    (lambda t: ([1.95, -0.87, 1.21], 150.0, 0.0), "deep"),  # turned 30 deg: pushed, it would turn further
    (lambda t: ([1.95 - 0.015 * t, -0.87, 1.21], 180.0, 0.0), "deep"),  # sliding out: not a push's case
    (None, "unseen"),  # looked at again from farther back
])
def test_only_a_bag_lying_flat_and_square_too_far_out_is_found_shallow(seen, end) -> None:
    _, figures = _seated("lower-right", seen, check="check_depth")
    assert figures["end"] == end, figures
