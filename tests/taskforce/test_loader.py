"""Invalid definitions are refused with the file and the line of the mistake."""

from __future__ import annotations

from pathlib import Path

import pytest

from flight.taskforce import BlockSpec, DefinitionError, build, load_spec
from tests.taskforce.helpers import REG

GOOD = """\
doc: a valid block
children:
  a: {type: counter, params: {ticks: 3}}
  b: relay
subscriptions:
  - self.start -> a.start
  - a.done -> b.start @high
  - {on: b.done, call: self.succeeded}
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "blk.yaml"
    p.write_text(text)
    return p


def _refused(tmp_path: Path, text: str) -> DefinitionError:
    p = _write(tmp_path, text)
    with pytest.raises(DefinitionError) as info:
        load_spec(p, REG)
    assert info.value.where.startswith(str(p) + ":"), info.value
    return info.value


def test_a_valid_file_loads(tmp_path: Path):
    spec = load_spec(_write(tmp_path, GOOD), REG)
    assert list(spec.children) == ["a", "b"] and spec.subscriptions[1].autonomy.name == "HIGH"


@pytest.mark.parametrize(
    "old, new, line, words",
    [
        ("b: relay", "b: relya", 4, "unknown task type 'relya'"),
        ("a.done -> b.start", "a.finished -> b.start", 7, "unknown event 'a.finished'"),
        ("a.done -> b.start", "q.done -> b.start", 7, "dangling subscription: source element 'q'"),
        ("a.done -> b.start", "a.done -> c.start", 7, "dangling subscription: target element 'c'"),
        ("a.done -> b.start", "a.done -> b.poke", 7, "has no handler 'poke'"),
        ("call: self.succeeded", "call: self.won", 8, "'self.won' is not an outcome"),
        ("b: relay", "b: relay\n  a: relay", 5, "duplicate name 'a'"),
        ("{ticks: 3}", "{ticks: 3, speed: 2}", 3, "unknown parameter 'speed'"),
        ("{ticks: 3}", "{ticks: three}", 3, "must be an integer"),
        ("{ticks: 3}", "{ticks: 0}", 3, "must be in [1, 10000000], got 0"),
        ("a.done -> b.start @high", "a.done -> b.start @max", 7, "unknown autonomy level"),
        ("doc: a valid block", "doc: a valid block\ncolour: red", 2, "unknown key 'colour'"),
        ("  - self.start -> a.start", "  - self.start => a.start", 6, "source.event -> target.handler"),
        ("  b: relay", "  b: [relay", 5, "not valid YAML"),
        ("{on: b.done, call: self.succeeded}", "{on: b.done, call: self.succeeded, autonomy: sometimes}", 8, "unknown autonomy"),
    ],
)
def test_each_invalid_definition_is_refused_with_file_and_line(tmp_path, old, new, line, words):
    assert old in GOOD
    err = _refused(tmp_path, GOOD.replace(old, new, 1))
    assert err.where.rsplit(":", 1)[1] == str(line), err
    assert words in err.message, err


def test_bad_parameter_inside_a_nested_block_points_at_the_inner_file(tmp_path: Path):
    (tmp_path / "inner.yaml").write_text(
        "params:\n  n: {type: int, default: 1, range: [1, 9]}\n"
        "children:\n  w: {type: counter, params: {ticks: $n}}\n"
        "subscriptions:\n  - self.start -> w.start\n  - w.done -> self.succeeded\n")
    (tmp_path / "outer.yaml").write_text(
        "children:\n  i: {type: inner, params: {n: 42}}\n"
        "subscriptions:\n  - self.start -> i.start\n")
    reg = type(REG)(parent=REG)
    reg.add_folder(tmp_path)
    with pytest.raises(DefinitionError) as info:
        reg.lookup("outer")
    assert info.value.where == f"{tmp_path / 'outer.yaml'}:2" and "must be in [1, 9], got 42" in info.value.message


def test_a_block_that_contains_itself_is_refused(tmp_path: Path):
    (tmp_path / "loop.yaml").write_text("children:\n  again: loop\nsubscriptions:\n  - self.start -> again.start\n")
    reg = type(REG)(parent=REG)
    reg.add_folder(tmp_path)
    with pytest.raises(DefinitionError, match="includes itself|contains itself"):
        reg.lookup("loop")


def test_python_definitions_are_checked_the_same_way_with_their_line():
    spec = BlockSpec("py")
    spec.add("a", "relay")
    spec.connect("a.done", "self.succeeded")
    spec.connect("a.nope", "self.succeeded"); line = __import__("inspect").currentframe().f_lineno  # noqa: E702
    with pytest.raises(DefinitionError) as info:
        build(spec, "py", REG)
    assert info.value.where == f"{__file__}:{line}" and "unknown event 'a.nope'" in info.value.message
    with pytest.raises(DefinitionError, match="duplicate element name 'a'"):
        spec.add("a", "relay")
    with pytest.raises(DefinitionError, match="unknown task type 'nothing'"):
        build(BlockSpec("x").add("n", "nothing"), "x", REG)
    with pytest.raises(DefinitionError, match=r"parameter 'max_failures': must be in \[1, 100\], got 0"):
        build(BlockSpec("x").add("w", "plan_watcher", max_failures=0), "x", REG)
