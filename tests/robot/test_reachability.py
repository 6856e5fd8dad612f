"""From the rack_front station in ops/map.yaml the right hand reaches the button and the handle."""

from __future__ import annotations

import mujoco
import numpy as np

from flight.robot.sim import model as robot_model
from tests.robot.ik_helper import solve_ik
from tests.robot.scripting import PALM_DOWN, POINT_AXES, button_front, handle_bar, station


def test_station_reaches_button_and_handle_within_limits(rig) -> None:
    m, d = rig.sim.model, rig.sim.data
    for name, value in station("rack_front").items():
        d.qpos[m.jnt_qposadr[m.joint(name).id]] = value
    mujoco.mj_forward(m, d)
    robot_geoms = {g for g in range(m.ngeom) if m.geom_contype[g] == 2}
    touching = [(m.geom(c.geom1).name, m.geom(c.geom2).name) for c in d.contact[: d.ncon]
                if {c.geom1, c.geom2} & robot_geoms]
    assert not touching, touching  # the ready posture is clear of the rack
    arm = robot_model.ARM_JOINTS["right"]
    button, bar = button_front(rig.oracle), handle_bar(rig.oracle)
    targets = [
        ("r_point", button - [0.06, 0, 0], POINT_AXES),
        ("r_point", button + [0.01, 0, 0], POINT_AXES),
        ("r_point", button + [0.01, 0, -0.02], POINT_AXES),
        ("r_palm", bar + [-0.02, 0, 0.095], PALM_DOWN),
        ("r_palm", bar + [-0.02, 0, 0.015], PALM_DOWN),
    ]
    specs = robot_model.joint_specs()
    for site, pos, axes in targets:
        q, perr, aerr = solve_ik(m, d.qpos.copy(), site, arm, np.asarray(pos), axes)
        assert perr < 2e-3 and aerr < 2e-2, (site, pos, perr, aerr)
        for name, value in zip(arm, q):
            assert specs[name].lower - 1e-9 <= value <= specs[name].upper + 1e-9
    # the shoulders stand 0.5-0.7 m behind the bag's face
    shoulder = d.xpos[m.body("r_link2").id]
    assert 0.5 <= bar[0] + 0.045 - shoulder[0] <= 0.7 + 1e-6


def test_free_hand_reads_no_wrench(rig) -> None:
    rig.robot.advance(0.5)
    for side in ("right", "left"):
        w = rig.robot.wrist_wrench(side)
        assert np.linalg.norm(w.force) < 0.2 and np.linalg.norm(w.torque) < 0.05, (side, w)
        assert max(rig.robot.touch(side).values()) == 0.0
