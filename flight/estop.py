"""The e-stop protocol: a tripped software e-stop stops the robot, pauses the block where it is
and asks the operator (help request ``estopN``, answers :data:`ESTOP_RESPONSES`); while it is
pending every other action is refused; ``reset`` clears the robot's faults (refused while a
cause persists) and the block goes on; ``abort`` ends it, the final report saying why."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from flight.dispatcher import Rejected
from flight.robot.interface import RobotFault, RobotInterface
from flight.taskforce import Engine, Task
from shared.clock import Clock
from shared.delivery import PRIORITY_CONTROL
from shared.operator_vocabulary import ESTOP_RESPONSES
from shared.protocol import Event, Message
from shared.states import ElementState

__all__ = ["EStop"]

log = logging.getLogger("flight.estop")
Send = Callable[[Message, int], Any]  # a message down, at a priority
Ask = Callable[[str, str, str, dict[str, Any], list[str]], None]  # (id, element, reason, context, responses)


class EStop:
    """The pending e-stop (its help request id) and how many there have been."""

    def __init__(self, robot: RobotInterface, clock: Clock, send: Send, ask: Ask) -> None:
        self.robot, self.clock, self._send, self._ask = robot, clock, send, ask
        self.pending: str | None = None  # the e-stop's help request while it is not reset
        self.count = 0
        self.reason = ""  # why the mission ended, once an abort answered an e-stop

    def trip(self, engine: Engine, faults: tuple[str, ...], mode: str = "") -> None:
        """A software e-stop: nothing may keep moving. The block pauses where it is (a cut
        motion is planned again from where the arm stopped once it resumes) and the operator is
        asked to clear the faults and reset, or to abort."""
        self.robot.stop()
        now = self.clock.now()
        log.error("e-stop during %s: %s", mode, faults)
        cut = [el.path for el in engine.root.walk() if isinstance(el, Task) and el.state is ElementState.RUNNING]
        self._send(Event(engine.root.path, "estop", now, {"faults": list(faults)}), PRIORITY_CONTROL)
        if engine.root.state is ElementState.RUNNING:
            engine.pause(engine.root.path)
        self.count += 1
        self.pending = f"estop{self.count}"
        context = {"faults": list(faults), "interrupted": cut,
                   "tried": "software e-stop: the arms hold where they stopped; clear the faults and "
                            "reset to continue (interrupted motions are planned again), or abort"}
        self._ask(self.pending, cut[-1] if cut else engine.root.path, "estop", context, list(ESTOP_RESPONSES))

    def guard(self, action: str) -> None:
        """While an e-stop is pending only its answers are taken."""
        if self.pending is not None and action not in ESTOP_RESPONSES:
            raise Rejected("bad_args", f"the robot is e-stopped ({self.pending}): reset or abort first")

    def reset(self, engine: Engine, request: str) -> None:
        """The operator's answer to an e-stop: clear the faults, then the paused block goes on.
        A fault whose cause persists refuses the reset; the request stays open."""
        pending = self.pending
        if pending is None:
            raise Rejected("bad_args", "no e-stop to reset")
        if request not in ("", pending):
            raise Rejected("bad_args", f"{request} is not the pending e-stop ({pending})")
        try:
            self.robot.reset()
        except RobotFault as exc:
            raise Rejected("failed", str(exc)) from None
        self.pending = None
        if engine.root.state is ElementState.PAUSED:
            engine.resume(engine.root.path)
        self._send(Event(engine.root.path, "estop_cleared", self.clock.now(), {}), PRIORITY_CONTROL)

    def end(self) -> str | None:
        """An abort answers a pending e-stop too (the mission ends saying why it stopped);
        returns that e-stop's request id, if there was one."""
        pending, self.pending = self.pending, None
        if pending is not None:
            self.reason = f"estop ({pending}), then aborted by the operator"
        return pending
