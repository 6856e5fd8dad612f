"""The flight's recording of the robot's body: every encoder sample it keeps is in the file,
sent in batches, the last partial batch included when the recording is closed; the wrists'
forces with them."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np

from flight.recording import FlightRecorder
from flight.robot.interface import JointState, Wrench
from flight.robot.sim.model import robot_mjcf


def _rows(rrd: Path, entity: str) -> int:
    exe = Path(sys.executable).with_name("rerun")
    out = subprocess.run([str(exe), "rrd", "print", "-vv", str(rrd)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return sum(int(n) for n in re.findall(rf"with (\d+) rows \([^)]*\) - {re.escape(entity)} ", out.stdout))


def _shapes(rrd: Path) -> dict[str, str]:
    """The robot's shape entities in the file (one per body and kind of geom), each with its archetype."""
    exe = Path(sys.executable).with_name("rerun")
    out = subprocess.run([str(exe), "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return dict(re.findall(r" - (/world/robot/\w+/\w+) - data columns: \[(\w+):", out.stdout))


def test_every_kept_body_pose_is_recorded_the_last_batch_on_close(tmp_path: Path) -> None:
    model = mujoco.MjModel.from_xml_string(robot_mjcf())
    names = tuple(model.joint(j).name for j in range(model.njnt))
    rec = FlightRecorder(tmp_path, "run-r", model, state_period=0.1, state_batch=10)
    zeros = np.zeros(len(names))
    read: list[str] = []

    def wrench(side: str) -> Wrench:
        read.append(side)
        return Wrench(np.array([3.0, 4.0, 0.0]), np.zeros(3), 0.0)

    for i in range(25):  # 25 samples 0.11 s apart: two whole batches and five left over at the close
        rec.robot_state(JointState(names, np.full(len(names), 0.01 * i), zeros, zeros, 0.11 * (i + 1)), wrench=wrench)
    rec.robot_state(JointState(names, zeros, zeros, zeros, 2.80), wrench=wrench)  # within state_period: not kept
    rec.close()
    assert _rows(rec.file, "/world/robot/carriage") == 25
    assert _rows(rec.file, "/world/robot/head") == 25
    assert len(read) == 50  # both wrists, at the kept samples only
    assert _rows(rec.file, "/robot/wrist_force/right") == 25 and _rows(rec.file, "/robot/wrist_force/left") == 25
    # the whole body is drawn: every visible geom of the model as its shape (the arms are capsules and cylinders)
    shapes = _shapes(rec.file)
    kinds = {mujoco.mjtGeom.mjGEOM_BOX: ("boxes", "Boxes3D"), mujoco.mjtGeom.mjGEOM_CAPSULE: ("capsules", "Capsules3D"),
             mujoco.mjtGeom.mjGEOM_CYLINDER: ("cylinders", "Cylinders3D"),
             mujoco.mjtGeom.mjGEOM_SPHERE: ("ellipsoids", "Ellipsoids3D")}
    expected = {f"/world/robot/{model.body(model.geom_bodyid[g]).name}/{kinds[int(model.geom_type[g])][0]}":
                kinds[int(model.geom_type[g])][1] for g in range(model.ngeom)
                if model.geom_group[g] < 3 and model.geom_bodyid[g] > 0}
    assert shapes == expected and {"Capsules3D", "Cylinders3D"} <= set(shapes.values())
