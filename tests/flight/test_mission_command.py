"""The built-in mission's command takes its Block's params as arguments, checked against their
declarations before anything starts: a wrong one is refused with its reason, nothing runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from flight.app import FlightApp
from flight.autonomy import Autonomy
from flight.dispatcher import Rejected
from flight.simhost import SimHost
from scenarios.offline_link import offline_endpoint
from shared.clock import ManualClock
from shared.protocol import Command


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory):
    run_dir = tmp_path_factory.mktemp("flight")
    clock = ManualClock()
    app = FlightApp(offline_endpoint(run_dir, clock), clock, {})
    host = SimHost(run_dir, clock, seed=0, faults=[])
    auto = Autonomy(app, host.robot, clock, run_dir, "test", planner_wrapper=host.planner)
    yield app, auto
    auto.close()
    host.close()


@pytest.mark.parametrize(("args", "words"), [
    ({"search_budget_s": 5.0}, "search_budget_s"),            # below its range [10, 600]
    ({"search_budget_s": "60"}, "search_budget_s: must be a number, got '60'"),
    ({"hurry": True}, "unknown arguments ['hurry']"),
    ({"slot": "attic"}, "no slot 'attic'"),
])
def test_a_wrong_argument_is_refused_and_nothing_starts(flight, args: dict, words: str) -> None:
    app, auto = flight
    with pytest.raises(Rejected) as err:
        app.dispatcher.resolve(Command("remove-ctb", args))
    assert err.value.code == "bad_args" and words in err.value.detail, err.value.detail
    assert auto.engine is None


@pytest.mark.parametrize(("mission", "args", "words"), [
    ("stow-ctb", {"slot": "cellar"}, "slot: no slot 'cellar' in the map"),
    ("transfer-ctb", {"to": "attic"}, "to: no slot 'attic' in the map"),
    ("transfer-ctb", {"from": "lower-left", "to": "lower-left"}, "from and to name the same slot (lower-left)"),
    ("transfer-ctb", {"from": "rack2-lower-middle"}, "from and to name the same slot (rack2-lower-middle)"),  # `to`'s default
    ("transfer-ctb", {"search_budget_s": 1.0}, "search_budget_s"),
])
def test_a_stow_or_transfer_with_a_wrong_slot_is_refused_and_nothing_starts(flight, mission: str, args: dict,
                                                                            words: str) -> None:
    app, auto = flight
    with pytest.raises(Rejected) as err:
        app.dispatcher.resolve(Command(mission, args))
    assert err.value.code == "bad_args" and words in err.value.detail, err.value.detail
    assert auto.engine is None


def test_a_declared_param_goes_to_the_mission(flight) -> None:
    app, auto = flight
    command = Command("remove-ctb", {"search_budget_s": 60.0, "slot": "lower-left"})
    app.dispatcher.resolve(command)(command, app)
    [search] = [el for el in auto.engine.root.walk() if el.path.endswith("press_buckle.recover")]
    assert search.p["time_budget_s"] == 60.0, search.p
    assert app.store.get("mission.params") == {"slot": "lower-left", "search_budget_s": 60.0}
