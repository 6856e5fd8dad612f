"""Uplinked procedures on board (flight/procedures.py): a procedure that passes both checks is
kept and survives a restart; one that fails either is refused whole, naming every problem with
its line, and nothing of it is kept; it may not take a name the library or a command has."""

from __future__ import annotations

import zlib
from pathlib import Path

import pytest

import flight.task_library  # noqa: F401  (registers the robot's library)
from flight.procedures import ProcedureLibrary, ProcedureRefused
from flight.task_library import MISSION_FILE
from flight.taskforce import Engine, build
from shared.clock import ManualClock
from shared.store import Store

SHORT = """doc: wait, then say done
outcomes: [succeeded, failed]
params:
  pause_s: {type: float, default: 0.2, range: [0.0, 5.0]}
children:
  hold: {type: wait, params: {duration: $pause_s}}
subscriptions:
  - self.start -> hold.start
  - hold.done -> self.succeeded
"""


def _library(tmp_path: Path) -> ProcedureLibrary:
    return ProcedureLibrary(Store(tmp_path / "flight.db"), {"remove_ctb": MISSION_FILE})


def test_a_procedure_is_kept_runs_by_name_and_survives_a_restart(tmp_path: Path) -> None:
    lib = _library(tmp_path)
    lib.upload("wait_a_bit", zlib.compress(SHORT.encode()), taken={"ping", "tree"})
    assert lib.uplinked() == ["wait_a_bit"] and "wait_a_bit" in lib.manifest().elements
    again = _library(tmp_path)  # the flight restarted
    assert again.uplinked() == ["wait_a_bit"]
    clock = ManualClock()
    engine = Engine(build(again.spec("wait_a_bit"), "wait_a_bit", again.registry, {"pause_s": 0.5}), clock)
    engine.start()
    while not engine.finished and clock.now() < 5.0:
        engine.tick()
        clock.advance(0.05)
    assert engine.outcome == "succeeded" and clock.now() == pytest.approx(0.5, abs=0.11)


@pytest.mark.parametrize("text,words", [
    (SHORT.replace("type: wait,", "type: wiat,"), "wait_a_bit.yaml:6: children.hold.type: unknown task type 'wiat'"),
    (SHORT.replace("$pause_s", "$pause"), "wait_a_bit.yaml:6: children.hold.params.duration: '$pause' names no"),
    (SHORT.replace("hold.done", "hold.finished"), "wait_a_bit.yaml:9: subscriptions[1]: unknown event 'hold.finished'"),
    (SHORT.replace("default: 0.2", "default: 9.0"), "wait_a_bit.yaml:4: bad parameter declaration"),
    (SHORT + "  - hold.done -> hold.start\n  - nowhere.done -> self.failed\n", "source element 'nowhere'"),
])
def test_a_wrong_procedure_is_refused_whole_with_every_line(tmp_path: Path, text: str, words: str) -> None:
    lib = _library(tmp_path)
    with pytest.raises(ProcedureRefused, match=words.replace("[", r"\[").replace("]", r"\]").replace("$", r"\$")):
        lib.upload("wait_a_bit", zlib.compress(text.encode()), taken=set())
    assert lib.uplinked() == [] and _library(tmp_path).uplinked() == []


def test_a_new_version_that_fails_keeps_the_old_one(tmp_path: Path) -> None:
    lib = _library(tmp_path)
    lib.upload("wait_a_bit", zlib.compress(SHORT.encode()), taken=set())
    with pytest.raises(ProcedureRefused):
        lib.upload("wait_a_bit", zlib.compress(SHORT.replace("type: wait,", "type: wiat,").encode()), taken=set())
    assert "hold" in lib.spec("wait_a_bit").children and lib.spec("wait_a_bit").children["hold"].type == "wait"
    assert _library(tmp_path).spec("wait_a_bit").children["hold"].type == "wait"


@pytest.mark.parametrize("name,data,words", [
    ("remove_ctb", zlib.compress(SHORT.encode()), "already a command or part of the flight's library"),
    ("plan_step", zlib.compress(SHORT.encode()), "already a command or part of the flight's library"),
    ("ping", zlib.compress(SHORT.encode()), "already a command"),
    ("bad name!", zlib.compress(SHORT.encode()), "must be a word"),
    ("bomb", zlib.compress(b"a" * (10 * 1024 * 1024)), "inflates beyond"),
    ("junk", b"\x01\x02not deflated", "does not inflate"),
    ("latin", zlib.compress("doc: caf\xe9".encode("latin-1")), "not UTF-8"),
])
def test_names_and_bytes_that_cannot_be_a_procedure_are_refused(tmp_path: Path, name: str, data: bytes, words: str) -> None:
    lib = _library(tmp_path)
    with pytest.raises(ProcedureRefused, match=words):
        lib.upload(name, data, taken={"ping", "tree"})
    assert lib.uplinked() == []


@pytest.mark.slow
def test_the_flight_sends_its_library_keeps_an_uplinked_procedure_and_runs_it_by_name(tmp_path: Path) -> None:
    # the commands as the dispatcher hands them over (authenticated already): `library` sends
    # the manifest down, `procedure` keeps one, and its name is then a command whose arguments
    # are the procedure's params, checked before it starts
    from flight.app import FlightApp
    from flight.autonomy import Autonomy
    from flight.dispatcher import Rejected
    from flight.simhost import SimHost
    from scenarios.offline_link import offline_endpoint
    from shared.procedure import Manifest
    from shared.protocol import Command, Event, FinalReport, decode

    clock = ManualClock()
    app = FlightApp(offline_endpoint(tmp_path, clock), clock, {})
    host = SimHost(tmp_path, clock, seed=1)
    auto = Autonomy(app, host.robot, clock, tmp_path, "test", planner_wrapper=host.planner)
    sent: list[object] = []
    send = app.endpoint.send
    app.endpoint.send = lambda payload, **kw: (sent.append(decode(payload)), send(payload, **kw))[1]  # type: ignore[method-assign]

    def run(command_name: str, **args: object) -> None:
        command = Command(command_name, args)
        app.dispatcher.resolve(command)(command, app)

    try:
        run("library")
        library = [m for m in sent if isinstance(m, Event) and m.name == "library"]
        assert library and "remove_ctb" in Manifest.decode(library[0].data["manifest"]).elements
        with pytest.raises(Rejected, match="wait_a_bit.yaml:6: children.hold.type"):
            run("procedure", name="wait_a_bit", data=zlib.compress(SHORT.replace("type: wait,", "type: wiat,").encode()))
        with pytest.raises(Rejected, match="no command 'wait_a_bit'"):
            app.dispatcher.resolve(Command("wait_a_bit", {}))
        run("procedure", name="wait_a_bit", data=zlib.compress(SHORT.encode()))
        with pytest.raises(Rejected, match=r"parameter 'pause_s': must be in \[0, 5\], got 60.0"):
            app.dispatcher.resolve(Command("wait_a_bit", {"pause_s": 60.0}))
        with pytest.raises(Rejected, match="unknown arguments"):
            app.dispatcher.resolve(Command("wait_a_bit", {"slot": "x"}))
        run("wait_a_bit", pause_s=0.3)
        assert auto.engine is not None and auto.engine.root.name == "wait_a_bit"
        while not auto.engine.finished and clock.now() < 5.0:
            if not auto.tick():
                clock.advance(0.05)
        assert auto.engine.outcome == "succeeded"
        assert app.store.get("mission.procedure") == "wait_a_bit"
        final = [m for m in sent if isinstance(m, FinalReport)]
        assert final and final[-1].figures["compute_s"] > 0.0
    finally:
        auto.close()
        host.close()
        app.endpoint.store.close()  # the flight process is gone: its key lock with it
        app.endpoint.seal.close()
    # the flight restarts: the kept procedure is a command again, the mission is rebuilt from its
    # journal, and what the robot computed so far still counts
    again = FlightApp(offline_endpoint(tmp_path, clock), clock, {})
    host = SimHost(tmp_path, clock, seed=1)
    auto = Autonomy(again, host.robot, clock, tmp_path, "test", planner_wrapper=host.planner)
    try:
        assert "wait_a_bit" in again.dispatcher.names()
        assert auto.engine is not None and auto.engine.root.name == "wait_a_bit" and auto.engine.finished
        assert auto.compute.total_s == pytest.approx(final[-1].figures["compute_s"], abs=2e-3)
    finally:
        auto.close()
        host.close()
