"""The buckle lets go only when its button is pushed along its axis hard enough."""

from __future__ import annotations

import mujoco
import numpy as np

from flight.robot.sim.faults import BuckleStiff
from flight.robot.sim.restraint import RELEASE_FORCE
from tests.robot.conftest import make_rig
from tests.robot.scripting import button_front, go_to_station, press


def test_press_on_the_button_releases_the_strap(rig) -> None:
    go_to_station(rig.robot)
    press(rig.robot, rig.sim, button_front(rig.oracle))
    assert not rig.oracle.strap_latched()
    rig.robot.advance(1.5)
    assert rig.oracle.strap_released(), rig.oracle.strap_travel()
    assert abs(rig.oracle.bag_displacement()) < 0.005  # the press did not shove the bag


def test_the_same_press_two_centimetres_low_does_nothing(rig) -> None:
    go_to_station(rig.robot)
    peak = press(rig.robot, rig.sim, button_front(rig.oracle) + np.array([0.0, 0.0, -0.02]))
    assert peak > RELEASE_FORCE  # it pushed as hard, on the housing
    assert rig.oracle.button_travel() < 1e-3
    assert rig.oracle.strap_latched() and not rig.oracle.strap_released()


def _push_button(rig, force: float, duration: float = 0.5) -> None:
    """Apply ``force`` N to the button along its axis (a calibrated push, no hand)."""
    m, d = rig.sim.model, rig.sim.data
    body = m.body("buckle_button").id
    axis = d.xmat[body].reshape(3, 3) @ np.array([-1.0, 0.0, 0.0])
    d.xfrc_applied[body, :3] = force * axis
    rig.robot.advance(duration)
    d.xfrc_applied[body, :3] = 0.0


def test_release_threshold_is_about_fifteen_newtons(rig) -> None:
    _push_button(rig, 0.95 * RELEASE_FORCE)
    assert rig.oracle.strap_latched()
    _push_button(rig, 1.05 * RELEASE_FORCE)
    assert not rig.oracle.strap_latched()


def test_a_stiff_buckle_needs_more_force() -> None:
    r = make_rig(faults=(BuckleStiff(force_n=2.0 * RELEASE_FORCE),))
    _push_button(r, 1.5 * RELEASE_FORCE)
    assert r.oracle.strap_latched()
    _push_button(r, 2.3 * RELEASE_FORCE)
    assert not r.oracle.strap_latched()
    assert mujoco.mj_name2id(r.sim.model, mujoco.mjtObj.mjOBJ_JOINT, "buckle_button_slide") >= 0
