"""The link seal: authenticated encryption of every bundle, per-direction keys of a key and an
epoch, counters that never repeat and a replay window that survives restarts, kept in the key
folder; and the rules that refuse a side whose state was lost until a new epoch is set up."""

from __future__ import annotations

import dataclasses
import json
import sqlite3
import struct

import pytest

from scenarios.run import ensure_key
from shared.auth import Key, generate_key, load_key, rotate_key
from shared.bundle import AckBundle, DataBundle, StreamAck, decode_bundle, encode_bundle
from shared.seal import MAX_SEAL_OVERHEAD, LinkSeal, SealRefused, SealSetupError
from shared.seal_state import RX_WINDOW, TX_BLOCK, locked, state_path, write_fresh

BUNDLE = DataBundle("g", 0, 7, 12.5, 3600, 2, b"remove-ctb slot=lower-left", tx=1)


@pytest.fixture
def keys(tmp_path):
    generate_key(tmp_path, "k1")
    return tmp_path


def _pair(keys, key_id=None):
    return LinkSeal.load(keys, "g", key_id), LinkSeal.load(keys, "f", key_id)


def _refusal(seal: LinkSeal, raw: bytes) -> str:
    with pytest.raises(SealRefused) as err:
        seal.unseal(raw)
    return err.value.reason


def test_every_kind_of_bundle_goes_both_ways_unreadable_and_within_64_bytes(keys):
    g, f = _pair(keys)
    ack = AckBundle("f", 99, 12, (StreamAck(0, 7, ((9, 11),)),))
    for sender, receiver, bundle in ((g, f, BUNDLE), (g, f, dataclasses.replace(BUNDLE, skip=True, payload=b"")),
                                     (f, g, ack), (f, g, dataclasses.replace(BUNDLE, source="f", stream=1))):
        plain = encode_bundle(bundle)
        sealed = sender.seal(plain)
        assert b"remove-ctb" not in sealed and plain[1:] not in sealed
        assert len(sealed) - len(plain) == sender.overhead <= 64
        assert decode_bundle(receiver.unseal(sealed)) == bundle
    assert g.opened == f.sealed == 2 and f.opened == g.sealed == 2
    long_id = "x" * 32
    generate_key(keys, long_id)
    assert LinkSeal.load(keys, "g", long_id).overhead == MAX_SEAL_OVERHEAD <= 64


def test_no_byte_of_a_sealed_bundle_can_be_changed(keys):
    g, f = _pair(keys)
    sealed = g.seal(encode_bundle(BUNDLE))
    for i in range(len(sealed)):  # the header (key id, epoch, counter) and every bundle field inside
        bad = bytearray(sealed)
        bad[i] ^= 0x01
        assert _refusal(f, bytes(bad)) in ("not_sealed", "unknown_key", "wrong_epoch", "forged"), i
    assert _refusal(f, sealed[:-1]) == "forged"
    assert _refusal(f, sealed[:10]) == "not_sealed"
    assert _refusal(f, b"") == "not_sealed"
    assert decode_bundle(f.unseal(sealed)) == BUNDLE  # none of those burned its counter
    assert f.refused["forged"] > 0 and f.opened == 1


def test_header_fields_are_bound_not_only_checked(keys, tmp_path_factory):
    """A header rewritten to values the receiver would take still fails: they are the AEAD's
    associated data and part of the key derivation."""
    g, f = _pair(keys)
    sealed = g.seal(encode_bundle(BUNDLE))
    n = sealed[1]
    at = 2 + n + 4  # the counter
    fresh = struct.pack(">Q", _counter(sealed) + 1000)
    assert _refusal(f, sealed[:at] + fresh + sealed[at + 8:]) == "forged"
    secret = load_key(keys / "k1.key").secret
    as_k2 = bytes([sealed[0], 2]) + b"k2" + sealed[2 + n:]  # the same secret under another key id
    assert _refusal(_receiver(tmp_path_factory.mktemp("k2"), "k2", secret, 1), as_k2) == "forged"
    as_epoch_2 = sealed[:2 + n] + struct.pack(">I", 2) + sealed[2 + n + 4:]  # ... and under the next epoch
    assert _refusal(_receiver(tmp_path_factory.mktemp("e2"), "k1", secret, 2), as_epoch_2) == "forged"
    assert decode_bundle(f.unseal(sealed)) == BUNDLE


def _receiver(folder, key_id: str, secret: bytes, epoch: int) -> LinkSeal:
    """A flight seal of ``key_id`` with ``secret`` at ``epoch`` (a fresh state made for it)."""
    key = Key(key_id, secret, epoch)
    (folder / f"{key_id}.key").write_text(json.dumps({"key_id": key_id, "secret": secret.hex(), "epoch": epoch}))
    with locked(folder, key_id):
        write_fresh(folder, key, "f")
    return LinkSeal.load(folder, "f", key_id)


def test_direction_key_and_epoch_are_each_refused(keys, tmp_path_factory):
    g, f = _pair(keys)
    up = g.seal(encode_bundle(BUNDLE))
    down = f.seal(encode_bundle(dataclasses.replace(BUNDLE, source="f")))
    assert _refusal(g, up) == "forged"  # a reflected bundle: the other direction's key
    assert _refusal(f, down) == "forged"
    other = tmp_path_factory.mktemp("other")
    generate_key(other, "k1")  # the same id, another secret
    intruder = LinkSeal.load(other, "g")
    assert _refusal(f, intruder.seal(encode_bundle(BUNDLE))) == "forged"
    generate_key(other, "k0")
    assert _refusal(f, LinkSeal.load(other, "g", "k0").seal(encode_bundle(BUNDLE))) == "unknown_key"
    old = g.seal(encode_bundle(BUNDLE))
    g.close()
    f.close()
    rotate_key(keys, "k1")
    g2, f2 = _pair(keys)
    assert (g2.epoch, f2.epoch) == (2, 2)
    assert _refusal(f2, old) == "wrong_epoch"
    assert decode_bundle(f2.unseal(g2.seal(encode_bundle(BUNDLE)))) == BUNDLE


def test_replays_are_refused_across_a_restart_and_counters_never_repeat(keys):
    g, f = _pair(keys)
    sent = [g.seal(encode_bundle(dataclasses.replace(BUNDLE, seq=i))) for i in range(1, 6)]
    for raw in sent[:3]:
        f.unseal(raw)
    assert _refusal(f, sent[0]) == "replayed"
    f.persist()
    f.close()  # a killed process: the lock goes, nothing else is written
    g.close()
    g, f = _pair(keys)  # the state reloaded from the key folder
    assert [_refusal(f, raw) for raw in sent[:3]] == ["replayed"] * 3
    assert decode_bundle(f.unseal(sent[3])).seq == 4  # never seen: still good after the restart
    before = _counter(sent[-1])
    after = _counter(g.seal(encode_bundle(BUNDLE)))
    assert after > before and after - before <= TX_BLOCK + 1  # a reserved block skipped, nothing reused


def _counter(sealed: bytes) -> int:
    n = sealed[1]
    return struct.unpack(">Q", sealed[2 + n + 4:2 + n + 12])[0]


def test_below_the_window_is_too_old(keys):
    g, f = _pair(keys)
    first = g.seal(encode_bundle(BUNDLE))
    for _ in range(RX_WINDOW):
        g.seal(b"")
    f.unseal(g.seal(encode_bundle(BUNDLE)))
    assert _refusal(f, first) == "too_old"


def test_a_side_holds_its_key_and_rotation_waits_for_it(keys):
    g = LinkSeal.load(keys, "g")
    with pytest.raises(SealSetupError, match="in use by another ground process"):
        LinkSeal.load(keys, "g")
    with pytest.raises(SealSetupError, match="in use"):
        rotate_key(keys, "k1")
    g.close()
    assert rotate_key(keys, "k1").epoch == 2


def test_lost_or_foreign_state_refuses_the_epoch_until_a_new_one(keys, tmp_path_factory):
    state_path(keys, "k1", "f").unlink()
    with pytest.raises(SealSetupError, match=r"no link state.*refused.*ground keys rotate"):
        LinkSeal.load(keys, "f")
    rotate_key(keys, "k1")
    assert LinkSeal.load(keys, "f").epoch == 2
    # the state of another secret under the same id is not this key's
    other = tmp_path_factory.mktemp("other")
    generate_key(other, "k1")
    state_path(other, "k1", "g").replace(state_path(keys, "k1", "g"))
    with pytest.raises(SealSetupError, match="another key"):
        LinkSeal.load(keys, "g")


def test_broken_state_and_old_key_files_are_refused_naming_the_file(keys):
    state_path(keys, "k1", "g").write_bytes(b"not a database, just text")
    with pytest.raises(SealSetupError, match=r"k1\.g\.state: file: not a link state"):
        LinkSeal.load(keys, "g")
    conn = sqlite3.connect(state_path(keys, "k1", "f"))
    conn.execute("UPDATE state SET tx_reserved = -5")
    conn.commit()
    conn.close()
    with pytest.raises(SealSetupError, match=r"k1\.f\.state: tx_reserved: expected an integer in \[0, "):
        LinkSeal.load(keys, "f")
    rotate_key(keys, "k1")
    rotate_key(keys, "k1")
    data = json.loads((keys / "k1.key").read_text())
    (keys / "k1.key").write_text(json.dumps({**data, "epoch": 2}))  # an old copy of the key file
    with pytest.raises(SealSetupError, match="epoch: the state is at epoch 3 but the key file at 2"):
        LinkSeal.load(keys, "f")


def test_the_demo_sets_up_an_epoch_for_a_key_from_before_epochs(tmp_path):
    (tmp_path / "dev.key").write_text(json.dumps({"key_id": "dev", "secret": "ab" * 32}))
    with pytest.raises(SealSetupError, match="no link epoch set up"):
        LinkSeal.load(tmp_path, "f")
    said: list[str] = []
    ensure_key(tmp_path, said.append)
    assert "set up epoch 1" in said[0]
    ensure_key(tmp_path, said.append)  # nothing has used epoch 1 yet: nothing to do
    assert len(said) == 1 and load_key(tmp_path / "dev.key").epoch == 1
    LinkSeal.load(tmp_path, "f").close()  # a session used it
    ensure_key(tmp_path, said.append)  # a new run is a new session: a new epoch, quietly
    assert len(said) == 1 and load_key(tmp_path / "dev.key").epoch == 2
    state_path(tmp_path, "dev", "f").unlink()  # the flight's state lost: a new epoch, and the operator is told
    ensure_key(tmp_path, said.append)
    assert "set up epoch 3" in said[1] and load_key(tmp_path / "dev.key").epoch == 3
