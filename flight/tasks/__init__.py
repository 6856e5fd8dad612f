"""The robot's library Tasks and Blocks for TaskForce: joint moves, perception waits and checks,
Affordance Task steps (plan, execute, verify), holding checks, recovery. Importing this package registers them."""

from pathlib import Path

from flight.taskforce import REGISTRY
from flight.tasks import affordance, holding, inspection, lifting, motion, perception, recovery, standing, stowing  # noqa: F401  (register the Tasks)

LIBRARY_FOLDER = Path(__file__).resolve().parent / "library"
MISSION_FILE = LIBRARY_FOLDER / "remove_ctb.yaml"  # the remove-ctb mission Block
INSPECT_FILE = LIBRARY_FOLDER / "inspect_rack.yaml"  # the inspect-rack mission Block
STOW_FILE = LIBRARY_FOLDER / "stow_ctb.yaml"  # the stow-ctb mission Block
TRANSFER_FILE = LIBRARY_FOLDER / "transfer_ctb.yaml"  # the transfer-ctb mission Block
TELEOP_STEPS_FILE = Path(__file__).resolve().parent / "teleop_steps.yaml"  # the `step` command's steps
REGISTRY.add_folder(LIBRARY_FOLDER)
