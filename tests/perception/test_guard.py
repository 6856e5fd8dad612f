"""Perception never reaches ground truth: no module of it imports the simulator or its oracle."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FORBIDDEN = ("flight.robot.sim", "mujoco", "scenarios", "tests")


def imports_of(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_perception_and_topics_never_import_the_simulator():
    files = sorted((ROOT / "flight" / "perception").rglob("*.py")) + [ROOT / "flight" / "topics.py"]
    assert len(files) > 5
    for f in files:
        bad = [n for n in imports_of(f) if any(n == x or n.startswith(x + ".") for x in FORBIDDEN)]
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"
