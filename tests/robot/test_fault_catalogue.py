"""The fault catalogue is the one home of the fault vocabulary: its factories hand each
parameter to the simulation's fault under the same name, and the scenario file's check, the
runner and the sim host all read the same registry."""

from __future__ import annotations

import dataclasses

import pytest

from flight import simhost
from flight.robot.sim.fault_catalogue import FAULTS, Applies, FaultContext, FaultError, fault_kind
from flight.robot.sim.faults import JointFault
from scenarios import scenario_file
from scenarios.scenario_file import ScenarioError, parse_fault_arg

# One concrete value per parameter of every fault the sim host builds.
_SAMPLES = {"object": "restraint", "offset_m": [0.0, 0.0, -0.02], "rot_deg": [0.0, 5.0, 0.0], "std_m": 0.003,
            "std_deg": 2.0, "share": 0.2, "force_n": 30.0, "mu": 1.2, "count": 2, "at_s": 4.0, "start_s": 1.0,
            "duration_s": 3.0}


@pytest.mark.parametrize("name", [n for n, k in FAULTS.items() if k.build is not None])
def test_a_factory_keeps_every_parameters_name(name: str) -> None:
    """No renaming layer: each parameter (but the object, which names the markers) is the fault's
    field of that name, with the value given."""
    kind = FAULTS[name]
    params = {key: _SAMPLES[key] for key in kind.params}
    built = kind.build(params, FaultContext(seed=5, markers={"restraint": (3, 4)}, since=10.0))
    assert built
    for fault in built:
        fields = {f.name for f in dataclasses.fields(fault)}
        for key, value in params.items():
            if key == "object":
                continue
            assert key in fields, f"{name}.{key} is not a field of {type(fault).__name__}"
            got = getattr(fault, key)
            assert (list(got) if isinstance(got, tuple) else got) == value, (name, key)


def test_timed_faults_count_from_the_mission_start() -> None:
    (fault,) = FAULTS["estop_fault"].build({"at_s": 4.0}, FaultContext(seed=0, since=10.0))
    assert isinstance(fault, JointFault) and fault.at_time == 14.0


def test_the_scenario_file_and_the_sim_host_read_one_registry() -> None:
    """The same object, not a copy of its names."""
    assert scenario_file.FAULTS is FAULTS and simhost.fault_kind is fault_kind


def test_every_fault_says_where_it_is_applied() -> None:
    assert {k.applies for k in FAULTS.values()} == set(Applies)
    for kind in FAULTS.values():
        assert (kind.build is not None) == (kind.applies in (Applies.WORLD, Applies.MISSION)), kind.name


def test_the_sim_host_refuses_what_the_catalogue_does_not_have() -> None:
    with pytest.raises(FaultError, match="unknown fault 'gremlins'; known: marker_displaced"):
        simhost._checked([{"name": "gremlins", "params": {}}])
    with pytest.raises(FaultError, match=r"fault bag_friction: unknown parameter\(s\) \['friction'\], missing \['mu'\]"):
        simhost._checked([{"name": "bag_friction", "params": {"friction": 0.9}}])
    with pytest.raises(FaultError, match=r"faults\[0\] must be"):
        simhost._checked(["bag_friction"])
    with pytest.raises(FaultError, match="no object 'gizmo' in the object dictionary"):
        FAULTS["marker_displaced"].build({"object": "gizmo", "offset_m": [0, 0, 0]},
                                         FaultContext(seed=0, markers={"restraint": (3,)}))


def test_a_fault_added_to_the_catalogue_is_accepted_by_the_command_line(monkeypatch) -> None:
    """parse_fault_arg checks against the catalogue itself (no list of its own)."""
    with pytest.raises(ScenarioError, match="fault.name: must be one of marker_displaced"):
        parse_fault_arg("gremlins:count=5")
    monkeypatch.setitem(FAULTS, "gremlins", dataclasses.replace(FAULTS["plan_failures"], name="gremlins"))
    assert parse_fault_arg("gremlins:count=5") == ("gremlins", {"count": 5})
    assert simhost._checked([{"name": "gremlins", "params": {"count": 5}}])[0]["name"] == "gremlins"
