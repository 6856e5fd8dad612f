"""Messages round-trip, stay small, and bad bytes always give one clear error."""

from __future__ import annotations

import msgpack
import pytest
from hypothesis import given, settings, strategies as st

from shared.bundle import AckBundle, DataBundle, StreamAck, decode_bundle, encode_bundle
from shared.codec import DecodeError, Limits, pack, unpack
from shared.protocol import (
    Ack, CameraView, Command, Event, FinalReport, HelpRequest, OperatorAction, Rejection, StateChange,
    PROTOCOL_VERSION as V, StateReport, TemplateShape, TemplateView, TreeEdge, TreeElement, TreeSnapshot, decode,
    encode,
)
from shared.states import ElementState, element_id

MESSAGES = [
    Command("ping", {"n": 1, "note": "hi"}, 12.5, 600.0, "op", "k1", 7, b"\x01" * 32),
    OperatorAction("retry", "remove_ctb.grasp", "h3", {"dx": 0.01}, 1.0, 60.0, "op", "k1", 8, b""),
    Ack("op.7", 13.0),
    Rejection("op.7", "bad_mac", "the MAC does not verify", 13.0),
    Event("remove_ctb.press", "pong", 14.0, {"issued_at": 12.5}),
    HelpRequest("h3", "remove_ctb.grasp", "no_ik", {"tried": ["a", "b"], "pose": [0.1, 0.2]},
                ["retry", "skip"], b"\xff\xd8jpeg", 15.0),
    HelpRequest("h4", "remove_ctb.press", "not_released", {}, ["adjust"], b"\xff\xd8jpeg", 16.0, CameraView(
        "head_left", [640, 480], [514.7, 514.7, 319.5, 239.5], [1.5, 0.26, 1.7, 0.27, -0.53, 0.68, -0.43], [
            TemplateView("restraint", "restraint_buckle", [2.03, -0.2, 1.13, 0.0, 0.0, 0.0, 1.0], [0.0] * 6,
                         [TemplateShape("box", [0.015, 0.045, 0.075], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]),
                          TemplateShape("cylinder", [0.009, 0.003], [0.018, 0.0, -0.03], [0.7, 0.0, 0.7, 0.0])]),
            TemplateView("ctb", "ctb", None, [0.0] * 6, [])])),
    StateReport([StateChange(element_id("remove_ctb.press"), ElementState.RUNNING, 160, 3)]),
    TreeSnapshot(17.0, 1.0, 2, 4, [TreeElement("remove_ctb", "remove_ctb", "block", ElementState.RUNNING),
                                   TreeElement("remove_ctb.press", "press", "task", ElementState.IDLE)],
                 [TreeEdge("remove_ctb.press", "done", "remove_ctb.verify", "start", 0)]),
    FinalReport("success", 18.0, {"duration_s": 100.0}),
]


@pytest.mark.parametrize("message", MESSAGES, ids=lambda m: type(m).__name__)
def test_round_trip(message):
    assert decode(encode(message)) == message


def test_state_change_is_tiny_on_the_wire_with_its_bundle():
    report = StateReport([StateChange(0xFFFFFFFF, ElementState.SUCCEEDED, 0xFFFFFFFF, 0xFFFF)])  # largest fields
    bundle = DataBundle("f", 1, 40000, 1.7e9, 3600, 1, encode(report), tx=1, copy=0, copies=1)
    assert len(encode_bundle(bundle)) <= 48


def test_command_protocol_overhead_is_small():
    cmd = Command("ping", {}, 1.7e9, 600.0, "operator", "k1a2b3c", 123456, b"\x00" * 32)
    raw = encode_bundle(DataBundle("g", 0, 123456, 1.7e9, 3600, 2, encode(cmd)))
    assert len(raw) - len(pack("ping")) - len(pack({})) <= 200


@pytest.mark.parametrize("bad, why", [
    (pack([1, V, "ping"]), "expected 8 fields"),
    (pack([1, V + 1, "ping", {}, 1.0, 1.0, "op", "k", 1, b""]), "version"),
    (pack([99, V]), "unknown message type"),
    (pack([1, V, "pi ng", {}, 1.0, 1.0, "op", "k", 1, b""]), "not a name"),
    (pack([1, V, "ping", {"a": 1}, "soon", 1.0, "op", "k", 1, b""]), "Command.issued_at"),
    (pack([2, V, "explode", "", "", {}, 1.0, 1.0, "op", "k", 1, b""]), "not one of"),
    (pack([7, V, [[1, 99, 10, 1]]]), "state"),
    (pack([7, V, [[1, 2, 1.5, 1]]]), "dt"),
    (pack([7, V, [[1, 2, 10, 70000]]]), "seq"),
    (pack({"type": 1}), "array"),
    (b"\x91" * 50 + b"\x01", "nesting"),
    (pack([1, V, "ping", {1: 2}, 1.0, 1.0, "op", "k", 1, b""]), "msgpack"),
    (b"\xcb\x7f\xf8\x00\x00\x00\x00\x00\x00", "non-finite"),
    (b"", "empty"),
    (pack([6, V, "h", "e", "r", {}, [], None, 1.0, ["cam", [640, 480], [0, 1, 2, 3], [0] * 7, []]]), "focal"),
    (pack([6, V, "h", "e", "r", {}, [], None, 1.0, ["cam", [640, 480], [1, 1, 2, 3], [0] * 6, []]]),
     "HelpRequest.view.pose: expected 7"),
    (pack([6, V, "h", "e", "r", {}, [], None, 1.0, ["cam", [640, 480], [1, 1, 2, 3], [0] * 7,
                                                   [["o", "t", None, [0] * 6, [["cone", [1], [0] * 3, [1, 0, 0, 0]]]]]]]),
     "not one of box"),
])
def test_malformed_messages_name_the_fault(bad, why):
    with pytest.raises(DecodeError, match=why):
        decode(bad)


def test_limits_refuse_big_input():
    with pytest.raises(DecodeError, match="exceeds"):
        unpack(b"\x00" * 100, Limits(max_bytes=50))
    with pytest.raises(DecodeError):
        unpack(pack("x" * 5000))
    with pytest.raises(DecodeError):
        unpack(pack(list(range(2000))))


def test_bundles_round_trip():
    d = DataBundle("g", 3, 9, 5.5, 60, 2, b"abc", tx=2, copy=1, copies=3)
    a = AckBundle("f", 4, 300, (StreamAck(0, 5, ((7, 9), (12, 12))),), copy=0, copies=2)
    assert decode_bundle(encode_bundle(d)) == d
    assert decode_bundle(encode_bundle(a)) == a


plain = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**64 - 1) | st.floats() | st.text(max_size=20) | st.binary(max_size=20),
    lambda children: st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=5), children, max_size=5),
    max_leaves=30,
)


def _must_answer_clearly(data: bytes) -> None:
    for parse in (decode, decode_bundle):
        try:
            parse(data)
        except DecodeError as exc:
            assert str(exc)


@settings(max_examples=1000, deadline=None)
@given(st.binary(max_size=300))
def test_fuzz_random_bytes(data):
    _must_answer_clearly(data)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 12), st.lists(plain, max_size=12))
def test_fuzz_structured(type_code, fields):
    _must_answer_clearly(msgpack.packb([type_code, 1, *fields], use_bin_type=True))
    _must_answer_clearly(msgpack.packb([16 | (type_code % 3), *fields], use_bin_type=True))


@settings(max_examples=500, deadline=None)
@given(st.sampled_from([encode(m) for m in MESSAGES]), st.data())
def test_fuzz_mutated_valid_messages(raw, data):
    i = data.draw(st.integers(0, len(raw) - 1))
    b = data.draw(st.integers(0, 255))
    mutated = raw[:i] + bytes([b]) + raw[i + 1:]
    _must_answer_clearly(mutated)
    _must_answer_clearly(mutated[: data.draw(st.integers(0, len(mutated)))])
