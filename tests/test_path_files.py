"""Paths from files (whipple_rl.paths.files): JSON elements, CSV waypoints, bad input."""
import json
import math

import numpy as np
import pytest

from whipple_rl.paths import Arc, LaneChange, Line, Path
from whipple_rl.paths.files import load_path_file, path_from_dict

ISSUE_EXAMPLE = {"elements": [{"type": "line", "length": 12.0},
                              {"type": "arc", "radius": 15.0, "angle": 1.5708},
                              {"type": "lane_change", "length": 20.0, "width": 3.0}]}


def write(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text if isinstance(text, str) else json.dumps(text))
    return f


def test_json_elements_give_the_same_path_as_the_classes(tmp_path):
    path = load_path_file(write(tmp_path, "p.json", ISSUE_EXAMPLE))
    ref = Path.from_elements([Line(12.0), Arc(15.0, 1.5708), LaneChange(20.0, 3.0)])
    assert path.length == pytest.approx(ref.length, rel=1e-12)
    for s in np.linspace(0.0, ref.length, 17):
        np.testing.assert_allclose(path.position(s), ref.position(s), atol=1e-12)
    assert not path.closed


def test_json_right_turn_start_and_heading():
    path = path_from_dict({"elements": [{"type": "arc", "radius": 10.0, "angle": math.pi / 2, "turn": "right"}],
                           "start": [1.0, 2.0], "heading": 0.5})
    np.testing.assert_allclose(path.position(0.0), [1.0, 2.0])
    assert float(path.heading(path.length)) == pytest.approx(0.5 - math.pi / 2)


def test_json_closed_loop_is_detected():
    loop = {"elements": [{"type": "arc", "radius": 10.0, "angle": 2 * math.pi}]}
    assert path_from_dict(loop).closed


def test_csv_waypoints_pass_through_every_point(tmp_path):
    pts = np.array([[0.0, 0.0], [10.0, 1.0], [20.0, -1.0], [30.0, 0.0]])
    text = "x,y\n" + "\n".join(f"{x},{y}" for x, y in pts) + "\n# a comment\n"
    path = load_path_file(write(tmp_path, "w.csv", text))
    d = [path.distance(p) for p in pts]
    assert max(d) < 1e-6
    assert path.length > 30.0


@pytest.mark.parametrize("data, words", [
    ({"elements": [{"type": "line", "length": 5.0}, {"type": "spiral", "length": 3.0}]},
     ["elements[1]", "'type'", "spiral", "line, arc, lane_change"]),
    ({"elements": [{"type": "line", "length": -2.0}]}, ["elements[0]", "'length'", "> 0"]),
    ({"elements": [{"type": "line", "length": 5.0}, {"type": "arc", "radius": 0.0, "angle": 1.0}]},
     ["elements[1]", "'radius'", "> 0"]),
    ({"elements": [{"type": "arc", "radius": -8.0, "angle": 1.0}]}, ["elements[0]", "'radius'"]),
    ({"elements": [{"type": "arc", "radius": 8.0}]}, ["elements[0]", "'angle'", "missing"]),
    ({"elements": [{"type": "lane_change", "length": 10.0, "width": "3"}]}, ["elements[0]", "'width'", "number"]),
    ({"elements": [{"type": "line", "length": 5.0, "lenght": 3.0}]}, ["elements[0]", "'lenght'"]),
    ({"elements": []}, ["'elements'"]),
    ([1, 2], ["object"]),
])
def test_bad_json_names_file_entry_and_field(tmp_path, data, words):
    f = write(tmp_path, "bad.json", data)
    with pytest.raises(ValueError) as info:
        load_path_file(f)
    message = str(info.value)
    assert str(f) in message
    for w in words:
        assert w in message, (w, message)


def test_json_that_does_not_parse(tmp_path):
    f = write(tmp_path, "broken.json", '{"elements": [{"type": "line", "length": 5.0},]}')
    with pytest.raises(ValueError, match="not valid JSON.*line 1"):
        load_path_file(f)


@pytest.mark.parametrize("text, words", [
    ("x,y\n1.0,2.0\n", ["two distinct"]),
    ("1,1\n1,1\n", ["row 2", "repeats"]),
    ("0,0\n1,abc\n", ["row 2", "numbers"]),
    ("0,0,0\n1,1,1\n", ["row 1", "two values"]),
    ("", ["two distinct"]),
])
def test_bad_csv(tmp_path, text, words):
    f = write(tmp_path, "bad.csv", text)
    with pytest.raises(ValueError) as info:
        load_path_file(f)
    assert str(f) in str(info.value)
    for w in words:
        assert w in str(info.value)


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_path_file(tmp_path / "nope.json")
    with pytest.raises(ValueError, match=r"\.json.*\.csv"):
        load_path_file(write(tmp_path, "p.yaml", "elements: []"))
