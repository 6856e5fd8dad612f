"""HMAC, key ids and the anti-replay window."""

from __future__ import annotations

import dataclasses
import threading

import pytest

from shared.auth import AuthError, ReplayWindow, Verifier, generate_key, load_keys, sign
from shared.protocol import Command, decode, encode


@pytest.fixture
def key(tmp_path):
    return generate_key(tmp_path, "k1")[0]


def _cmd(seq: int, issued: float = 100.0, **kw) -> Command:
    return Command("ping", kw, issued, 600.0, "op", "", seq)


def test_key_files(tmp_path, key):
    assert load_keys(tmp_path)["k1"].secret == key.secret
    assert (tmp_path / "k1.key").stat().st_mode & 0o777 == 0o600
    assert "secret" not in repr(key) and key.secret.hex() not in repr(key)
    with pytest.raises(FileExistsError):
        generate_key(tmp_path, "k1")


def test_racing_generators_make_one_key_and_readers_never_see_half_of_it(tmp_path):
    folder = tmp_path / "keys"
    made, errors, stop = [], [], threading.Event()

    def make() -> None:
        try:
            made.append(generate_key(folder, "dev")[0])
        except FileExistsError:
            pass

    def read() -> None:
        while not stop.is_set():
            try:
                load_keys(folder)
            except ValueError as exc:  # a half-written file
                errors.append(exc)

    readers = [threading.Thread(target=read) for _ in range(2)]
    for t in readers:
        t.start()
    makers = [threading.Thread(target=make) for _ in range(8)]
    for t in makers:
        t.start()
    for t in makers:
        t.join()
    stop.set()
    for t in readers:
        t.join()
    assert errors == []
    assert len(made) == 1 and load_keys(folder)["dev"].secret == made[0].secret
    names = sorted(p.name for p in folder.iterdir())  # no temporary file left
    assert names == ["dev.f.lock", "dev.f.state", "dev.g.lock", "dev.g.state", "dev.key"]


def test_signed_survives_the_wire_and_verifies(key):
    signed = sign(_cmd(1, b=2, a=1), key)
    Verifier({"k1": key}).verify(decode(encode(signed)), now=101.0)


@pytest.mark.parametrize("mutate, code", [
    (lambda c: dataclasses.replace(c, mac=b""), "unsigned"),
    (lambda c: dataclasses.replace(c, key_id="other"), "unknown_key"),
    (lambda c: dataclasses.replace(c, args={"a": 2}), "bad_mac"),
    (lambda c: dataclasses.replace(c, mac=bytes(32)), "bad_mac"),
])
def test_refusals(key, mutate, code):
    with pytest.raises(AuthError) as err:
        Verifier({"k1": key}).verify(mutate(sign(_cmd(1, a=1), key)), now=101.0)
    assert err.value.code == code


def test_expired_and_future(key):
    v = Verifier({"k1": key})
    with pytest.raises(AuthError, match="expired"):
        v.verify(sign(_cmd(1), key), now=701.0)
    with pytest.raises(AuthError, match="future"):
        v.verify(sign(_cmd(2, issued=1000.0), key), now=100.0)


def test_replay_window(key):
    v = Verifier({"k1": key})
    v.verify(sign(_cmd(10), key), 101.0)
    with pytest.raises(AuthError, match="replay"):
        v.verify(sign(_cmd(10), key), 101.0)
    v.verify(sign(_cmd(8), key), 101.0)  # late but inside the window
    v.verify(sign(_cmd(200), key), 101.0)
    with pytest.raises(AuthError, match="older than the window"):
        v.verify(sign(_cmd(100), key), 101.0)
    # state persists through a restart
    v2 = Verifier({"k1": key}, v.windows)
    with pytest.raises(AuthError, match="already used"):
        v2.verify(sign(_cmd(200), key), 101.0)


def test_forged_message_does_not_burn_its_sequence(key):
    v = Verifier({"k1": key})
    forged = dataclasses.replace(sign(_cmd(5), key), mac=bytes(32))
    with pytest.raises(AuthError):
        v.verify(forged, 101.0)
    v.verify(sign(_cmd(5), key), 101.0)


def test_window_bits():
    w = ReplayWindow()
    for s in (1, 2, 3, 70):
        assert w.check(s) is None
        w.accept(s)
    assert w.check(3) and w.check(70) and w.check(10) is None
