"""The operator's vocabulary, one home for both ends of the link: the actions an operator sends,
the answers a help request may offer, the autonomy levels, how far a correction may go, and the
failure reasons the operator answers by their name.

The ground checks an action against it before anything is signed (a typo costs a round trip
on a delayed link) and the flight checks it again on board (it never trusts the ground); both
read the names and the limits from here, so the two checks cannot drift apart."""

from __future__ import annotations

from enum import IntEnum, StrEnum

__all__ = [
    "Action",
    "OPERATOR_ACTIONS",
    "TASK_RESPONSES",
    "DEFAULT_RESPONSES",
    "ESTOP_RESPONSES",
    "AutonomyLevel",
    "AUTONOMY_LEVELS",
    "MAX_OFFSET_M",
    "MAX_ROTATION_DEG",
    "MAX_PLACE_M",
    "MAX_PLACE_RPY_DEG",
    "OVER_PAYLOAD",
]


class Action(StrEnum):
    """An operator action's name (``OperatorAction.action`` on the wire). Those a help request
    offers (``HelpRequest.responses``) are its answers."""

    RETRY = "retry"  # try the failed step again (to a check that asks: no, it did not move)
    SKIP = "skip"  # go on as if it succeeded (to a check that asks: yes, it moved)
    ADJUST = "adjust"  # set a template's offset in the planning scene, then try again
    PLACE = "place"  # put in a template perception has none of, then try again
    RESUME = "resume"  # resume a paused element (answering a request: as retry)
    ABORT = "abort"  # end the element, or the mission
    PAUSE = "pause"  # pause an element where it is
    AUTONOMY = "autonomy"  # set the autonomy level
    RESET = "reset"  # clear the robot's faults after an e-stop


OPERATOR_ACTIONS: tuple[Action, ...] = tuple(Action)
# What a Task's help request may offer; the engine hands the answer to the Task that asked.
TASK_RESPONSES: tuple[Action, ...] = (Action.RETRY, Action.SKIP, Action.ADJUST, Action.PLACE, Action.ABORT)
DEFAULT_RESPONSES: tuple[Action, ...] = (Action.RETRY, Action.SKIP, Action.ADJUST, Action.ABORT)  # unless the asker says
ESTOP_RESPONSES: tuple[Action, ...] = (Action.RESET, Action.ABORT)  # what an e-stop's help request offers


class AutonomyLevel(IntEnum):
    """FlexBE's levels. A transition marked with level L is taken by itself only while the
    engine's level is above L; at or below it the event waits for the operator's confirm.
    OFF marks (the default) never wait."""

    OFF = 0
    LOW = 1
    HIGH = 2
    FULL = 3

    @property
    def label(self) -> str:
        """The level's name as operators and files write it."""
        return self.name.lower()

    @classmethod
    def parse(cls, value: str | int | AutonomyLevel) -> AutonomyLevel:
        if isinstance(value, AutonomyLevel):
            return value
        if isinstance(value, int) and not isinstance(value, bool) and value in cls._value2member_map_:
            return cls(value)
        if isinstance(value, str) and value.upper() in cls.__members__:
            return cls[value.upper()]
        raise ValueError(f"unknown autonomy level {value!r} (known: {', '.join(AUTONOMY_LEVELS)})")

    def holds(self, engine_level: AutonomyLevel) -> bool:
        """True if a transition marked with this level must wait at ``engine_level``."""
        return self is not AutonomyLevel.OFF and self >= engine_level


AUTONOMY_LEVELS: tuple[str, ...] = tuple(level.label for level in sorted(AutonomyLevel, reverse=True))  # full .. off

# A template offset (``adjust``): the ground refuses an axis beyond these, the flight a
# translation longer than MAX_OFFSET_M or a rotation of more than MAX_ROTATION_DEG; more than
# that is no correction of a seen marker but a wrong template (``place`` it instead).
MAX_OFFSET_M = 0.10
MAX_ROTATION_DEG = 20.0
# A placement (``place``): farther than this from odom's origin is off the work site (mm typed for m).
MAX_PLACE_M = 3.0
MAX_PLACE_RPY_DEG = 360.0  # each of roll, pitch, yaw, degrees

# A failure reason a help request or a final report names that the operator answers without a
# retry: the robot found the bag heavier than its hands are rated to carry and set it back down
# (flight's make_up_lift); a person leaves such a bag for the crew.
OVER_PAYLOAD = "over_payload"
