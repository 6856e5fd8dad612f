"""The object dictionary: a good file loads; a bad one is refused naming the file and field."""

import textwrap

import numpy as np
import pytest

from flight.perception.dictionary import DictionaryError, load_dictionary
from flight.geometry import rotation_of

GOOD = """
aruco_dictionary: DICT_4X4_50
objects:
  ctb:
    template: ctb
    markers:
      - id: 7
        size: 0.05
        object_in_marker: {position: [0.0, -0.1, -0.125], rpy_deg: [0, 90, 0]}
      - id: 8
        size: 0.04
        quiet_zone: 0.008
        object_in_marker: {position: [0.1, 0.0, -0.125], rpy_deg: [0, 0, 0]}
  restraint:
    template: restraint_buckle
    markers:
      - {id: 3, size: 0.04, object_in_marker: {position: [0, 0, -0.01], rpy_deg: [10, 20, 30]}}
"""


def write(tmp_path, text):
    p = tmp_path / "objects.yaml"
    p.write_text(textwrap.dedent(text))
    return p


def test_good_file(tmp_path):
    d = load_dictionary(write(tmp_path, GOOD))
    assert d.aruco_dictionary == "DICT_4X4_50"
    assert set(d.objects) == {"ctb", "restraint"}
    obj, m = d.marker(8)
    assert obj.name == "ctb" and obj.template == "ctb" and m.size == 0.04 and m.quiet_zone == 0.008
    assert d.marker(99) is None
    assert d.marker_sizes() == {7: 0.05, 8: 0.04, 3: 0.04}
    _obj, m7 = d.marker(7)
    np.testing.assert_allclose(m7.object_in_marker.position, [0.0, -0.1, -0.125])
    # rpy [0, 90, 0] (extrinsic xyz): object +x is the marker's -z
    np.testing.assert_allclose(rotation_of(m7.object_in_marker).apply([1, 0, 0]), [0, 0, -1], atol=1e-12)
    _obj, m3 = d.marker(3)
    np.testing.assert_allclose(rotation_of(m3.object_in_marker).as_euler("xyz", degrees=True), [10, 20, 30])


@pytest.mark.parametrize(
    "old,new,field",
    [
        ("aruco_dictionary: DICT_4X4_50\n", "", "aruco_dictionary"),
        ("    template: ctb\n", "", "objects.ctb.template"),
        ("size: 0.05", "size: -0.05", "objects.ctb.markers[0].size"),
        ("size: 0.05", "size: big", "objects.ctb.markers[0].size"),
        ("id: 8", "id: 7", "objects.ctb.markers[1].id"),
        ("{id: 3,", "{id: 7,", "objects.restraint.markers[0].id"),
        ("id: 8", "id: 8.5", "objects.ctb.markers[1].id"),
        ("[0.0, -0.1, -0.125]", "[0.0, -0.1]", "objects.ctb.markers[0].object_in_marker.position"),
        ("rpy_deg: [10, 20, 30]", "rpy_deg: [10, .nan, 30]", "objects.restraint.markers[0].object_in_marker.rpy_deg[1]"),
        ("rpy_deg: [0, 0, 0]}", "}", "objects.ctb.markers[1].object_in_marker.rpy_deg"),
        ("quiet_zone: 0.008", "quiet_zone: -1", "objects.ctb.markers[1].quiet_zone"),
    ],
)
def test_bad_field_names_file_and_field(tmp_path, old, new, field):
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(DictionaryError) as err:
        load_dictionary(p)
    assert err.value.field == field
    assert str(p) in str(err.value) and field in str(err.value)


def test_the_project_dictionary_loads():
    from pathlib import Path

    d = load_dictionary(Path(__file__).resolve().parents[2] / "ops" / "objects.yaml")
    assert {"ctb", "restraint"} <= set(d.objects)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(DictionaryError, match="cannot read"):
        load_dictionary(tmp_path / "missing.yaml")
    with pytest.raises(DictionaryError, match="not valid YAML"):
        load_dictionary(write(tmp_path, "objects: [unclosed"))
    with pytest.raises(DictionaryError) as err:
        load_dictionary(write(tmp_path, "aruco_dictionary: DICT_4X4_50\nobjects: {}\n"))
    assert err.value.field == "objects"
    with pytest.raises(DictionaryError) as err:
        load_dictionary(write(tmp_path, "- just\n- a list\n"))
    assert "mapping" in err.value.reason
