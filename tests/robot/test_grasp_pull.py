"""A power grasp of the front handle and a pull draw the bag out, by contact only."""

from __future__ import annotations

import numpy as np

from tests.robot.scripting import back_carriage, button_front, go_to_station, grasp_handle, handle_bar, press


def test_grasp_and_pull_draws_the_bag_out_once_released(rig) -> None:
    go_to_station(rig.robot)
    press(rig.robot, rig.sim, button_front(rig.oracle))
    rig.robot.advance(1.0)
    assert rig.oracle.strap_released()
    grasp_handle(rig.robot, rig.sim, handle_bar(rig.oracle))
    assert abs(rig.oracle.bag_displacement()) < 0.03  # reaching and closing the hook barely move it
    touch = rig.robot.touch("right")
    assert sum(touch.values()) > 1.0, touch  # the hand is on the handle
    back_carriage(rig.robot, 0.45, 3.0)
    assert rig.oracle.bag_displacement() >= 0.3
    # the bag came by contact (free joint, no weld): it stays on the ledge, upright enough
    assert rig.oracle.object_pose("ctb").position[2] > 1.15
    assert not rig.robot.fault_state().estop


def test_a_latched_strap_blocks_the_bag(rig) -> None:
    go_to_station(rig.robot)
    grasp_handle(rig.robot, rig.sim, handle_bar(rig.oracle))
    back_carriage(rig.robot, 0.3, 3.0)
    assert rig.oracle.strap_latched()
    assert rig.oracle.bag_displacement() < 0.02
    assert np.isfinite(rig.robot.wrist_wrench("right").force).all()
