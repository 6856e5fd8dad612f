"""Test configuration: the project root on sys.path, EGL for MuJoCo, and the whole missions
first (the longest tests start while there is work for the other core to do beside them)."""

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """A stable sort, the same on every xdist worker: tests marked slow first."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
