"""Autonomy code never reaches ground truth: no imports of the oracle or the faults, and the
robot interface returns only what the robot's own sensors give."""

from __future__ import annotations

import ast
import dataclasses
import sys
import typing
from pathlib import Path

import numpy as np

from flight.robot import interface
from flight.robot.sim import model as robot_model

ROOT = Path(__file__).resolve().parents[2]
GROUND_TRUTH = {"flight.robot.sim.oracle", "flight.robot.sim.faults", "flight.robot.sim.fault_catalogue"}
# The harness's side of the fence inside the flight process: the oracle and the faults
# themselves, the sim host that builds the world with the harness's faults and writes the
# judge's truth file, and the process entry point that wires the host and the autonomy apart.
HARNESS_SIDE = GROUND_TRUTH | {"flight.simhost", "flight.__main__"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            out.update(a.value for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str))
    return out


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _flight_graph() -> dict[str, set[str]]:
    """flight module -> the flight modules it imports (directly)."""
    modules = {_module(p): p for p in (ROOT / "flight").rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for imported in _imports(path):
            while imported and imported not in modules:
                imported = imported.rpartition(".")[0]  # "pkg.mod.Name" -> "pkg.mod"
            if imported and imported != name:
                deps.add(imported)
        graph[name] = deps
    return graph


def test_no_autonomy_module_reaches_the_oracle_or_faults() -> None:
    """Not directly, and not through another module (the closure of flight-internal imports)."""
    graph = _flight_graph()
    assert GROUND_TRUTH <= set(graph)
    offenders = []
    for name in sorted(set(graph) - HARNESS_SIDE):
        seen, todo = set(), [name]
        while todo:
            for dep in graph[todo.pop()]:
                if dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
        if seen & (GROUND_TRUTH | {"flight.simhost"}):
            offenders.append(f"{name} -> {sorted(seen & (GROUND_TRUTH | {'flight.simhost'}))}")
    assert not offenders, offenders


def test_the_guard_sees_every_import_form(tmp_path: Path, monkeypatch) -> None:
    probe = tmp_path / "flight" / "perception" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text("from ..robot.sim import oracle\nimport flight.robot.sim.faults as f\n"
                     "importlib.import_module('flight.simhost')\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = _imports(probe)
    assert {"flight.robot.sim.oracle", "flight.robot.sim.faults", "flight.simhost"} <= found


_ALLOWED_TYPES = {
    "tuple[str, ...]", "JointState", "Pose", "CameraFrame", "None", "TrajectoryStatus", "dict[str, float]",
    "Wrench", "FaultState", "float",
}


def test_interface_returns_only_sensor_types() -> None:
    for name, fn in vars(interface.RobotInterface).items():
        if name.startswith("_") or not callable(fn):
            continue
        ret = fn.__annotations__.get("return")
        assert ret in _ALLOWED_TYPES, (name, ret)
    for cls in (interface.JointState, interface.CameraFrame, interface.Wrench, interface.FaultState):
        for f in dataclasses.fields(cls):
            assert "world" not in f.name and "true" not in f.name


def _snapshot(robot) -> list:
    """Every non-image value the interface returns, flattened."""
    frame = robot.capture("head_left")
    values = [robot.joint_state().position, robot.base_in_odom().position, frame.pose_in_base.position,
              frame.pose_in_base.quaternion, frame.base_in_odom.position, robot.wrist_wrench("right").force,
              np.array(list(robot.touch("right").values()))]
    return [np.asarray(v, float).copy() for v in values]


def test_interface_values_do_not_depend_on_where_the_world_is(rig) -> None:
    robot = rig.robot
    assert isinstance(robot, interface.RobotInterface)
    names = set(robot.joint_names())
    world_joints = {rig.sim.model.joint(i).name for i in range(rig.sim.model.njnt)} - names
    assert world_joints == {"ctb_free", "restraint_strap_slide", "buckle_button_slide"}
    assert names == set(robot_model.JOINT_NAMES)
    before = _snapshot(robot)
    # move the bag and open the strap behind the robot's back: nothing it reports may change
    adr = rig.sim.model.jnt_qposadr[rig.sim.world.joint("ctb_free")]
    rig.sim.data.qpos[adr : adr + 3] += [0.1, 0.05, 0.0]
    rig.sim.data.qpos[rig.sim.model.jnt_qposadr[rig.sim.world.joint("restraint_strap_slide")]] = 0.2
    rig.sim.sync_kinematics()
    after = _snapshot(robot)
    for a, b in zip(before, after):
        assert np.allclose(a, b)
    assert typing.get_type_hints(interface.RobotInterface.capture)["return"] is interface.CameraFrame
