"""The robot's library of Tasks and Blocks for TaskForce (the engine, :mod:`flight.taskforce`): joint
moves, perception waits and checks, Affordance Task steps (plan, execute, verify), holding checks,
recovery; the Block files are under ``blocks/``. Importing this package registers them."""

from pathlib import Path

from flight.task_library import (  # noqa: F401  (register the Tasks)
    affordance, backing_off, bag_size, gripping, headroom, holding, inspection, landing, lifting, motion, perception, rack_frames,
    recovery, standing, stowing, travel, weighing,
)
from flight.taskforce import REGISTRY

BLOCKS_FOLDER = Path(__file__).resolve().parent / "blocks"
MISSION_FILE = BLOCKS_FOLDER / "remove_ctb.yaml"  # the remove-ctb mission Block
INSPECT_FILE = BLOCKS_FOLDER / "inspect_rack.yaml"  # the inspect-rack mission Block
STOW_FILE = BLOCKS_FOLDER / "stow_ctb.yaml"  # the stow-ctb mission Block
TRANSFER_FILE = BLOCKS_FOLDER / "transfer_ctb.yaml"  # the transfer-ctb mission Block
TELEOP_STEPS_FILE = Path(__file__).resolve().parent / "teleop_steps.yaml"  # the `step` command's steps
REGISTRY.add_folder(BLOCKS_FOLDER)
