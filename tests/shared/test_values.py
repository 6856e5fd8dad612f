"""The one home of value rules (shared/values.py): each rule refuses what breaks it with the
field's path and the shared wording, converts what it accepts, and a file's reader names the
file; Param's check is these rules."""

from __future__ import annotations

import math

import pytest

from shared import values
from shared.errors import FieldError, FileFieldError, in_file
from shared.params import Param


def _refused(check, *args, **kw) -> FieldError:
    with pytest.raises(FieldError) as info:
        check(*args, **kw)
    return info.value


def test_a_number_is_finite_and_not_a_bool_and_comes_back_a_float() -> None:
    assert values.number(3, "x") == 3.0 and isinstance(values.number(3, "x"), float)
    for bad in ("3", True, None, math.nan, math.inf, [1.0]):
        err = _refused(values.number, bad, "up.delay_s")
        assert (err.where, err.problem) == ("up.delay_s", f"must be a finite number, got {bad!r}")
    assert str(_refused(values.number, "heavy", "bag.mass_kg", low=1.8, high=15.0, unit="kg")) == \
        "bag.mass_kg: must be a finite number in [1.8, 15] kg, got 'heavy'"


@pytest.mark.parametrize("kw, ok, bad, words", [
    ({"low": 0.0, "high": 1.0}, (0, 0.5, 1), (-0.01, 1.01), "must be in [0, 1], got"),
    ({"low": 0.0, "high": 500.0, "open_low": True}, (1e-9, 500), (0, 500.5), "must be in (0, 500], got"),
    ({"low": 0.0}, (0, 1e12), (-1,), "must be >= 0, got -1"),
    ({"low": 0.0, "open_low": True}, (0.1,), (0,), "must be > 0, got 0"),
    ({"high": 5.0}, (-1e9, 5), (5.5,), "must be <= 5, got 5.5"),
    ({"low": 1.0, "high": 1e7}, (1, 1e7), (0,), "must be in [1, 10000000], got 0"),
    ({"low": 0.0, "high": 0.005}, (0.005,), (0.0051,), "must be in [0, 0.005], got 0.0051"),
    ({"low": 1.8, "high": 15.0, "unit": "kg"}, (1.8, 15), (-2,), "must be in [1.8, 15] kg, got -2"),
])
def test_a_range_takes_its_ends_refuses_beyond_them_and_says_the_range(kw, ok, bad, words) -> None:
    for value in ok:
        assert values.number(value, "f", **kw) == value
    for value in bad:
        assert words in _refused(values.number, value, "f", **kw).problem


def test_an_open_high_end_refuses_the_end_itself() -> None:
    assert values.number(0.999, "size", low=0.0, high=1.0, open_low=True, open_high=True) == 0.999
    err = _refused(values.number, 1.0, "size", low=0.0, high=1.0, open_low=True, open_high=True, unit="m")
    assert err.problem == "must be in (0, 1) m, got 1.0"
    assert _refused(values.number, 5, "x", high=5.0, open_high=True).problem == "must be < 5, got 5"


def test_a_typed_value_is_read_as_a_number_when_it_is_one() -> None:
    assert [values.from_text(t) for t in ("5", "-2.5", "1e3", "inf", "abc", "")] == [5, -2.5, 1000.0, math.inf, "abc", ""]
    assert isinstance(values.from_text("5"), int)
    err = _refused(values.number, values.from_text("x"), "--latency", low=0.0, high=1e5)
    assert str(err) == "--latency: must be a finite number in [0, 100000], got 'x'"


def test_a_hint_says_how_the_person_may_have_slipped() -> None:
    err = _refused(values.number, 2030.0, "position[0]", low=-3.0, high=3.0, unit="m", hint="metres, not millimetres")
    assert err.problem == "must be in [-3, 3] m, got 2030.0 (metres, not millimetres)"


def test_an_integer_is_an_int_in_its_range() -> None:
    assert values.integer(5, "trials", low=1, high=10) == 5
    assert _refused(values.integer, 2.0, "trials", low=1, high=10).problem == "must be an integer in [1, 10], got 2.0"
    assert "must be an integer" in _refused(values.integer, True, "trials").problem
    assert _refused(values.integer, 0, "trials", low=1, high=10).problem == "must be in [1, 10], got 0"


def test_a_choice_is_one_of_its_options_and_true_is_not_one() -> None:
    assert values.choice("tls", "mode", ("tls", "tcp")) == "tls"
    assert _refused(values.choice, "udp", "mode", ("tls", "tcp")).problem == "must be one of tls, tcp, got 'udp'"
    assert values.choice(1, "n", (1, 2)) == 1
    assert "must be one of 1, 2, got True" in _refused(values.choice, True, "n", (1, 2)).problem


def test_text_is_a_string_and_blank_only_when_allowed() -> None:
    assert values.text("ctb", "object") == "ctb" and values.text("", "doc", empty=True) == ""
    assert _refused(values.text, "  ", "object").problem == "must be non-empty text, got '  '"
    assert _refused(values.text, 3, "doc", empty=True).problem == "must be text, got 3"


def test_a_type_check_passes_an_int_for_a_float_never_a_bool_for_a_number() -> None:
    assert values.of_type(2, "speed", float) == 2.0 and isinstance(values.of_type(2, "speed", float), float)
    assert values.of_type(2, "n", (int, float)) == 2 and isinstance(values.of_type(2, "n", (int, float)), int)
    assert values.of_type({"a": 1}, "x", object) == {"a": 1}
    assert _refused(values.of_type, True, "speed", float).problem == "must be a number, got True"
    assert _refused(values.of_type, "60", "s", (float, list)).problem == "must be a number or a list, got '60'"
    assert values.of_type(False, "pause", bool) is False


def test_a_list_of_numbers_has_its_length_and_names_the_bad_element() -> None:
    assert values.numbers((1, 2, 3), "position", 3) == [1.0, 2.0, 3.0]
    assert _refused(values.numbers, [1, 2], "position", 3).problem == "must be a list of 3 numbers, got [1, 2]"
    assert _refused(values.numbers, "1,2,3", "position", 3).where == "position"
    err = _refused(values.numbers, [0, math.inf, 1], "objects.ctb.markers[0].position", 3)
    assert (err.where, err.problem) == ("objects.ctb.markers[0].position[1]", "must be a finite number, got inf")
    err = _refused(values.numbers, [0, 0, -3], "faults[0].params.offset_m", 3, low=-0.5, high=0.5)
    assert str(err) == "faults[0].params.offset_m[2]: must be in [-0.5, 0.5], got -3"
    assert values.sequence([1, "a"], "steps") == [1, "a"]


def test_sections_name_the_key_that_is_wrong_missing_or_unknown() -> None:
    assert values.mapping({"a": 1}, "up") == {"a": 1}
    assert str(_refused(values.mapping, [1, 2], "up")) == "up: must be a mapping, got [1, 2]"
    err = _refused(values.known, {"delay_s": 1, "delai_s": 2}, {"delay_s", "loss"}, "defaults.")
    assert str(err) == "defaults.delai_s: unknown field (allowed: delay_s, loss)"
    assert values.required({"name": "x"}, "name", "faults[0].") == "x"
    assert str(_refused(values.required, {}, "name", "faults[0].")) == "faults[0].name: required"


def test_a_long_value_is_cut_short_in_the_message() -> None:
    problem = _refused(values.text, b"\x00" * 10_000, "data").problem
    assert problem.endswith("...") and len(problem) < 120


class _FileError(FileFieldError):
    """A file's own error type, as each reader has one."""


def test_in_file_names_the_file_and_passes_another_files_error() -> None:
    with pytest.raises(_FileError) as info:
        with in_file("s.yaml", _FileError):
            values.integer(0, "trials", low=1, high=10)
    assert (info.value.source, info.value.where) == ("s.yaml", "trials")
    assert str(info.value) == "s.yaml: trials: must be in [1, 10], got 0"
    inner = _FileError("lunar.yaml", "up.delay_s", "must be >= 0, got -1")
    with pytest.raises(_FileError) as info:
        with in_file("s.yaml", _FileError):
            raise inner
    assert info.value is inner


def test_a_param_checks_with_the_shared_rules_and_names_itself() -> None:
    duration = Param("duration", float, 1.0, (0.0, 86400.0))
    assert duration.check(3) == 3.0
    assert str(_refused(duration.check, 100000)) == "parameter 'duration': must be in [0, 86400], got 100000"
    assert _refused(duration.check, 1e6, "children.pause.params.duration").where == "children.pause.params.duration"
    assert "must be an integer" in _refused(Param("ticks", int, 3, (1, 10)).check, "three").problem
    assert _refused(Param("x", float, range=(0.0, 5.0), open_low=True).check, 0.0).problem == "must be in (0, 5], got 0.0"
    assert _refused(Param("object", str, nonempty=True).check, "").problem == "must be non-empty text, got ''"
    assert Param("object", str).check("") == ""
    offset = Param("offset_m", list, range=(-0.5, 0.5), length=3)
    assert offset.check([0, 0, 0.1]) == [0.0, 0.0, 0.1]
    assert _refused(offset.check, [0, 0, 1], "offset_m").where == "offset_m[2]"


def test_a_params_choices_may_be_read_when_a_value_is_checked() -> None:
    steps = ["look"]
    step = Param("step", str, choices=lambda: tuple(steps))
    assert step.check("look") == "look"
    steps.append("pull")
    assert step.check("pull") == "pull"
    assert _refused(step.check, "push").problem == "must be one of look, pull, got 'push'"


def test_a_param_goes_through_the_manifest_with_all_its_rule() -> None:
    for p in (Param("offset_m", list, None, (-0.5, 0.5), doc="m", required=True, length=3),
              Param("force_n", float, 30.0, (0.0, 500.0), open_low=True), Param("object", str, nonempty=True),
              Param("side", str, "right", choices=("right", "left"))):
        assert Param.from_dict(p.name, p.to_dict()) == p
    assert "params.p.range" in str(_refused(Param.from_dict, "p", {"type": "float", "range": [1]}))
    assert "params.p.colour: unknown field" in str(_refused(Param.from_dict, "p", {"colour": "red"}))
    assert "must be one of int, float" in str(_refused(Param.from_dict, "p", {"type": "complex"}))
