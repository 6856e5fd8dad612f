"""The application messages of the link, versioned and compact.

Each message travels as a msgpack array ``[type, version, field1, field2, ...]`` (no field
names on the wire: a state change costs ~20 bytes, a command's protocol fields ~60). Decoding
validates every field's type and bounds and raises :class:`shared.codec.DecodeError` with the
message type and field named; a receiver never sees a half-valid message.

Uplink: :class:`Command`, :class:`OperatorAction` (both signed, see ``shared.auth``).
Downlink: :class:`Ack`, :class:`Rejection`, :class:`Event`, :class:`HelpRequest`,
:class:`StateReport`, :class:`TreeSnapshot`, :class:`FinalReport`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, NamedTuple

from shared.codec import DEFAULT_LIMITS, DecodeError, Limits, pack, unpack
from shared.operator_vocabulary import OPERATOR_ACTIONS
from shared.states import ElementState

__all__ = [
    "PROTOCOL_VERSION",
    "Message",
    "Signed",
    "Command",
    "OperatorAction",
    "Ack",
    "Rejection",
    "REJECTION_CODES",
    "Event",
    "HelpRequest",
    "StateReport",
    "StateChange",
    "TreeSnapshot",
    "TreeElement",
    "TreeEdge",
    "TIME_UNIT_S",
    "SEQ_MOD",
    "FinalReport",
    "CameraView",
    "TemplateView",
    "TemplateShape",
    "SHAPE_KINDS",
    "encode",
    "decode",
    "MAX_COMMAND_BYTES",
]

PROTOCOL_VERSION = 2  # 2: HelpRequest carries the snapshot camera's view
TIME_UNIT_S = 0.1  # a state change's time: whole 0.1 s since its tree's epoch (small ints on the wire)
SEQ_MOD = 1 << 16  # state changes are numbered on 16 bits, wrapping (see shared.tree_mirror)
MAX_COMMAND_BYTES = 4096  # uplink messages larger than this are rejected as oversized
REJECTION_CODES = (
    "malformed",  # bytes that do not decode to a known message
    "oversized",  # more than MAX_COMMAND_BYTES
    "unsigned",  # no MAC
    "unknown_key",  # key id not known on board
    "bad_mac",  # MAC does not verify: forged or corrupted
    "replay",  # sequence number already used or outside the anti-replay window
    "expired",  # issued_at + lifetime has passed
    "future",  # issued_at too far ahead of the board clock
    "unknown_command",  # no handler registered for the name
    "bad_args",  # the handler's argument check failed
    "unsupported",  # a message type the board does not take on the uplink
    "failed",  # the handler raised while running
)

Checker = Callable[[Any, str], Any]


# ---------------------------------------------------------------- field checkers
def _str(max_len: int = 256) -> Checker:
    def check(v: Any, where: str) -> str:
        if not isinstance(v, str):
            raise DecodeError(f"{where}: expected text, got {type(v).__name__}")
        if len(v) > max_len:
            raise DecodeError(f"{where}: text longer than {max_len}")
        return v

    return check


def _int(lo: int, hi: int) -> Checker:
    def check(v: Any, where: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise DecodeError(f"{where}: expected an integer, got {type(v).__name__}")
        if not lo <= v <= hi:
            raise DecodeError(f"{where}: {v} outside [{lo}, {hi}]")
        return v

    return check


def _float(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise DecodeError(f"{where}: expected a number, got {type(v).__name__}")
    if not math.isfinite(v):
        raise DecodeError(f"{where}: not finite")
    return float(v)


def _bytes(max_len: int) -> Checker:
    def check(v: Any, where: str) -> bytes:
        if not isinstance(v, bytes):
            raise DecodeError(f"{where}: expected bytes, got {type(v).__name__}")
        if len(v) > max_len:
            raise DecodeError(f"{where}: {len(v)} bytes exceed {max_len}")
        return v

    return check


def _optional(inner: Checker) -> Checker:
    def check(v: Any, where: str) -> Any:
        return None if v is None else inner(v, where)

    return check


def _list(inner: Checker, max_len: int) -> Checker:
    def check(v: Any, where: str) -> list:
        if not isinstance(v, list):
            raise DecodeError(f"{where}: expected a list, got {type(v).__name__}")
        if len(v) > max_len:
            raise DecodeError(f"{where}: more than {max_len} items")
        return [inner(x, f"{where}[{i}]") for i, x in enumerate(v)]

    return check


def _data(max_len: int = 64) -> Checker:
    """A small map of text keys to plain values (the codec already bounded their types)."""

    def check(v: Any, where: str) -> dict[str, Any]:
        if not isinstance(v, dict):
            raise DecodeError(f"{where}: expected a map, got {type(v).__name__}")
        if len(v) > max_len:
            raise DecodeError(f"{where}: more than {max_len} entries")
        for key in v:
            if not isinstance(key, str) or not key or len(key) > 64:
                raise DecodeError(f"{where}: keys must be text of 1..64 characters")
        return v

    return check


def _choice(options: tuple[str, ...]) -> Checker:
    def check(v: Any, where: str) -> str:
        if v not in options:
            raise DecodeError(f"{where}: {v!r} is not one of {', '.join(options)}")
        return v

    return check


def _name(v: Any, where: str) -> str:
    s = _str(64)(v, where)
    if not s or not all(c.isalnum() or c in "_-." for c in s):
        raise DecodeError(f"{where}: {s!r} is not a name (letters, digits, _ - .)")
    return s


def _state_change(v: Any, where: str) -> "StateChange":
    if not isinstance(v, list) or len(v) != 4:
        raise DecodeError(f"{where}: expected [element_id, state, dt, seq]")
    element = _int(0, 0xFFFFFFFF)(v[0], f"{where}.element_id")
    state = _int(0, max(ElementState))(v[1], f"{where}.state")
    dt = _int(0, 0xFFFFFFFF)(v[2], f"{where}.dt")
    return StateChange(element, ElementState(state), dt, _int(0, SEQ_MOD - 1)(v[3], f"{where}.seq"))


def _tree_element(v: Any, where: str) -> "TreeElement":
    if not isinstance(v, list) or len(v) != 4:
        raise DecodeError(f"{where}: expected [path, type, kind, state]")
    state = _int(0, max(ElementState))(v[3], f"{where}.state")
    return TreeElement(_str(256)(v[0], f"{where}.path"), _str(64)(v[1], f"{where}.type"),
                       _choice(("task", "block"))(v[2], f"{where}.kind"), ElementState(state))


def _tree_edge(v: Any, where: str) -> "TreeEdge":
    if not isinstance(v, list) or len(v) != 5:
        raise DecodeError(f"{where}: expected [source, event, target, handler, autonomy]")
    return TreeEdge(_str(256)(v[0], f"{where}.source"), _str(64)(v[1], f"{where}.event"),
                    _str(256)(v[2], f"{where}.target"), _str(64)(v[3], f"{where}.handler"),
                    _int(0, 255)(v[4], f"{where}.autonomy"))


SHAPE_KINDS = ("box", "cylinder", "sphere")  # a template's collision primitives (MuJoCo's half sizes)


def _floats(n: int) -> Checker:
    def check(v: Any, where: str) -> list[float]:
        if not isinstance(v, list) or len(v) != n:
            raise DecodeError(f"{where}: expected {n} numbers")
        return [_float(x, f"{where}[{i}]") for i, x in enumerate(v)]

    return check


def _shape(v: Any, where: str) -> "TemplateShape":
    if not isinstance(v, list) or len(v) != 4:
        raise DecodeError(f"{where}: expected [kind, size, position, quaternion]")
    return TemplateShape(_choice(SHAPE_KINDS)(v[0], f"{where}.kind"), _list(_float, 3)(v[1], f"{where}.size"),
                         _floats(3)(v[2], f"{where}.position"), _floats(4)(v[3], f"{where}.quaternion"))


def _template_view(v: Any, where: str) -> "TemplateView":
    if not isinstance(v, list) or len(v) != 5:
        raise DecodeError(f"{where}: expected [object, template, pose, offset, shapes]")
    return TemplateView(_name(v[0], f"{where}.object"), _name(v[1], f"{where}.template"),
                        _optional(_floats(7))(v[2], f"{where}.pose"), _floats(6)(v[3], f"{where}.offset"),
                        _list(_shape, 32)(v[4], f"{where}.shapes"))


def _camera_view(v: Any, where: str) -> "CameraView":
    if not isinstance(v, list) or len(v) != 5:
        raise DecodeError(f"{where}: expected [camera, size, intrinsics, pose, templates]")
    size = _list(_int(1, 8192), 2)(v[1], f"{where}.size")
    if len(size) != 2:
        raise DecodeError(f"{where}.size: expected [width, height]")
    k = _floats(4)(v[2], f"{where}.intrinsics")
    if k[0] <= 0 or k[1] <= 0:
        raise DecodeError(f"{where}.intrinsics: focal lengths must be positive")
    return CameraView(_name(v[0], f"{where}.camera"), size, k, _floats(7)(v[3], f"{where}.pose"),
                      _list(_template_view, 16)(v[4], f"{where}.templates"))


# ---------------------------------------------------------------- messages
@dataclass(frozen=True)
class Message:
    """Base of every message: a type code and a schema of (field, checker) in wire order."""

    TYPE: ClassVar[int] = 0
    SCHEMA: ClassVar[tuple[Checker, ...]] = ()

    def to_wire(self) -> list[Any]:
        return [self.TYPE, PROTOCOL_VERSION, *(_wire_value(getattr(self, f.name)) for f in dataclasses.fields(self))]

    @classmethod
    def from_wire(cls, values: list[Any]) -> "Message":
        names = [f.name for f in dataclasses.fields(cls)]
        if len(values) != len(names):
            raise DecodeError(f"{cls.__name__}: expected {len(names)} fields, got {len(values)}")
        checked = [check(v, f"{cls.__name__}.{n}") for n, check, v in zip(names, cls.SCHEMA, values)]
        return cls(*checked)


class Signed:
    """Mixin of the uplink messages that carry authentication fields (see shared.auth)."""

    sender: str
    key_id: str
    seq: int
    issued_at: float
    lifetime: float
    mac: bytes

    @property
    def id(self) -> str:
        """Unique per sender: the sender's monotonic sequence number."""
        return f"{self.sender}.{self.seq}"

    def unsigned(self) -> "Signed":
        return dataclasses.replace(self, mac=b"")  # type: ignore[type-var]


_AUTH_SCHEMA: tuple[Checker, ...] = (_float, _float, _name, _name, _int(0, 2**63 - 1), _bytes(64))


@dataclass(frozen=True)
class Command(Signed, Message):
    """An operator command to the flight side (``ping``, later tasks and blocks)."""

    TYPE: ClassVar[int] = 1
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_name, _data(64), *_AUTH_SCHEMA)
    name: str
    args: dict[str, Any] = field(default_factory=dict)
    issued_at: float = 0.0
    lifetime: float = 0.0
    sender: str = ""
    key_id: str = ""
    seq: int = 0
    mac: bytes = b""


@dataclass(frozen=True)
class OperatorAction(Signed, Message):
    """The operator's answer to a help request, or a control of the running behaviour."""

    TYPE: ClassVar[int] = 2
    SCHEMA: ClassVar[tuple[Checker, ...]] = (
        _choice(OPERATOR_ACTIONS), _str(256), _str(64), _data(64), *_AUTH_SCHEMA,
    )
    action: str
    target: str = ""  # element path ("" = the running Block)
    request: str = ""  # help request id this answers ("" for a plain control)
    params: dict[str, Any] = field(default_factory=dict)
    issued_at: float = 0.0
    lifetime: float = 0.0
    sender: str = ""
    key_id: str = ""
    seq: int = 0
    mac: bytes = b""


@dataclass(frozen=True)
class Ack(Message):
    """Application acknowledgement: the command was authenticated and accepted at ``t``."""

    TYPE: ClassVar[int] = 3
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_str(96), _float)
    command_id: str
    t: float


@dataclass(frozen=True)
class Rejection(Message):
    """A command refused on board, with a code from :data:`REJECTION_CODES`."""

    TYPE: ClassVar[int] = 4
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_str(96), _choice(REJECTION_CODES), _str(512), _float)
    command_id: str  # "" when the command could not even be decoded
    code: str
    detail: str
    t: float


@dataclass(frozen=True)
class Event(Message):
    """Something that happened on board (``pong``, task outcomes, ...)."""

    TYPE: ClassVar[int] = 5
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_str(256), _name, _float, _data(64))
    element: str
    name: str
    t: float
    data: dict[str, Any] = field(default_factory=dict)


class TemplateShape(NamedTuple):
    """One collision primitive of a template, in the object frame: ``size`` in MuJoCo's
    convention (box: 3 half extents; cylinder: radius, half length; sphere: radius)."""

    kind: str  # one of SHAPE_KINDS
    size: list[float]
    position: list[float]
    quaternion: list[float]  # w, x, y, z


class TemplateView(NamedTuple):
    """A template as the robot used it: ``pose`` the placement in odom ([x, y, z, qw, qx, qy,
    qz], None if the robot has none of the object), ``offset`` the operator's current one
    (dx, dy, dz m in odom, droll, dpitch, dyaw deg extrinsic about the object's origin), and
    the template's geometry."""

    object: str
    template: str
    pose: list[float] | None
    offset: list[float]
    shapes: list[TemplateShape]


class CameraView(NamedTuple):
    """The camera a snapshot was taken with: its image size, pinhole intrinsics
    ([fx, fy, cx, cy], pixels), the optical frame's pose in odom ([x, y, z, qw, qx, qy, qz];
    +z forward, +x right, +y down) from the robot's own kinematics and odometry, and the
    templates in the planning scene, so the ground can draw them over the picture."""

    camera: str
    size: list[int]  # width, height
    intrinsics: list[float]
    pose: list[float]
    templates: list[TemplateView]


@dataclass(frozen=True)
class HelpRequest(Message):
    """The robot is stuck and asks the operator; ``responses`` are the actions it accepts, and
    ``view`` says how the snapshot ``jpeg`` was taken (None when there is no picture)."""

    TYPE: ClassVar[int] = 6
    SCHEMA: ClassVar[tuple[Checker, ...]] = (
        _str(64), _str(256), _str(512), _data(64), _list(_choice(OPERATOR_ACTIONS), 8),
        _optional(_bytes(160 * 1024)), _float, _optional(_camera_view),
    )
    id: str
    element: str
    reason: str
    context: dict[str, Any]
    responses: list[str]
    jpeg: bytes | None
    t: float
    view: CameraView | None = None


@dataclass(frozen=True)
class StateChange:
    """One element's new state: ``dt`` in :data:`TIME_UNIT_S` since the tree's epoch (the
    :class:`TreeSnapshot` gives it), ``seq`` the engine's 16-bit change number, so a late or
    repeated change never undoes a newer one."""

    element_id: int  # shared.states.element_id of the element's dotted path
    state: ElementState
    dt: int
    seq: int

    def t(self, epoch: float) -> float:
        return epoch + self.dt * TIME_UNIT_S


@dataclass(frozen=True)
class StateReport(Message):
    """State changes of TaskForce elements (the ground mirrors the tree, shared.tree_mirror).
    One change is about 20 bytes, under 48 with its bundle."""

    TYPE: ClassVar[int] = 7
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_list(_state_change, 512),)
    changes: list[StateChange]


class TreeElement(NamedTuple):
    path: str
    type: str
    kind: str  # "task" | "block"
    state: ElementState


class TreeEdge(NamedTuple):
    """A subscription: ``source``'s ``event`` runs ``handler`` of ``target`` (at ``autonomy``)."""

    source: str
    event: str
    target: str
    handler: str
    autonomy: int


@dataclass(frozen=True)
class TreeSnapshot(Message):
    """The whole element tree (on request, or when a Block starts): ``epoch`` of the change
    times, the engine's autonomy level, ``seq`` of the next change, elements in tree order and
    the subscriptions between them."""

    TYPE: ClassVar[int] = 8
    SCHEMA: ClassVar[tuple[Checker, ...]] = (
        _float, _float, _int(0, 255), _int(0, SEQ_MOD - 1), _list(_tree_element, 1024), _list(_tree_edge, 1024),
    )
    t: float
    epoch: float
    autonomy: int
    seq: int
    elements: list[TreeElement]
    edges: list[TreeEdge] = field(default_factory=list)


@dataclass(frozen=True)
class FinalReport(Message):
    """A Block's end: outcome and figures."""

    TYPE: ClassVar[int] = 9
    SCHEMA: ClassVar[tuple[Checker, ...]] = (_str(64), _float, _data(64))
    outcome: str
    t: float
    figures: dict[str, Any] = field(default_factory=dict)


_TYPES: dict[int, type[Message]] = {
    cls.TYPE: cls
    for cls in (Command, OperatorAction, Ack, Rejection, Event, HelpRequest, StateReport, TreeSnapshot, FinalReport)
}


def _wire_value(v: Any) -> Any:
    if isinstance(v, StateChange):
        return [v.element_id, int(v.state), v.dt, v.seq]
    if isinstance(v, ElementState):
        return int(v)
    if isinstance(v, (list, tuple)):
        return [_wire_value(x) for x in v]
    if isinstance(v, dict):
        return {k: _wire_value(v[k]) for k in sorted(v)}
    if isinstance(v, float):
        return float(v)
    return v


def encode(message: Message) -> bytes:
    """Canonical bytes of a message (maps sorted by key, so signing is reproducible)."""
    return pack(message.to_wire())


def decode(data: bytes, limits: Limits = DEFAULT_LIMITS) -> Message:
    """Parse and validate one message, or raise :class:`DecodeError` naming the fault."""
    values = unpack(data, limits)
    if not isinstance(values, list) or len(values) < 2:
        raise DecodeError("a message is an array [type, version, fields...]")
    type_code, version = values[0], values[1]
    if isinstance(type_code, bool) or not isinstance(type_code, int) or type_code not in _TYPES:
        raise DecodeError(f"unknown message type {type_code!r}")
    if version != PROTOCOL_VERSION:
        raise DecodeError(f"unsupported protocol version {version!r} (this side speaks {PROTOCOL_VERSION})")
    try:
        return _TYPES[type_code].from_wire(values[2:])
    except DecodeError:
        raise
    except (TypeError, ValueError) as exc:  # a dataclass refusing a checked value
        raise DecodeError(f"{_TYPES[type_code].__name__}: {exc}") from None
