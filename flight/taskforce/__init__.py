"""TaskForce: Tasks composed into nested Blocks, talking only through events, run by a
single-threaded deterministic engine with watchers, operator control, autonomy levels, a
journal for crash recovery and compact state reports for the downlink.

Writing a robot Task (issue 7)::

    from flight.taskforce import Task, Param, register_task, handler

    @register_task("plan_arm")
    class PlanArm(Task):
        outcomes = ("planned", "failed")
        params = (Param("waypoint", str, required=True),)
        repeat_safe = True
        def on_start(self, event): ...          # begin (non-blocking)
        def update(self): ...                   # None while running, else an outcome
"""

from flight.taskforce.block import Block, BlockSpec, DefinitionError, build
from flight.taskforce.engine import Engine, OperatorError, PendingConfirm
from flight.taskforce.events import ElementEvent
from flight.taskforce.help import PendingHelp
from flight.taskforce.journal import Journal, read_journal
from flight.taskforce.library import FOLDER as LIBRARY_FOLDER
from flight.taskforce.loader import load_block, load_spec
from flight.taskforce.registry import REGISTRY, Registry, discover, register_block, register_task
from flight.taskforce.task import Param, Task, handler
from flight.taskforce.library import basic as _basic  # noqa: F401  (registers the generic Tasks)
from flight.taskforce import watchers as _watchers  # noqa: F401  (registers the watchers)

REGISTRY.add_folder(LIBRARY_FOLDER)

__all__ = [
    "Task", "Param", "handler", "register_task", "register_block", "discover", "Registry", "REGISTRY",
    "BlockSpec", "Block", "build", "DefinitionError", "load_spec", "load_block",
    "Engine", "OperatorError", "PendingConfirm", "ElementEvent", "PendingHelp",
    "Journal", "read_journal", "LIBRARY_FOLDER",
]
