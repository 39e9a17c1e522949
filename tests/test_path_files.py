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


# ---------------------------------------------------------------------------- --path FILE on the commands
def test_ride_and_plot_rides_a_path_file(tmp_path):
    from whipple_rl.evaluation.cli_ride import ride_and_plot
    from whipple_rl.evaluation.simple_policy import SteerIntoLeanPolicy

    f = write(tmp_path, "mine.json", {"elements": [{"type": "line", "length": 6.0},
                                                  {"type": "arc", "radius": 20.0, "angle": 0.3}]})
    summary = ride_and_plot(SteerIntoLeanPolicy(), str(f), 4.0, tmp_path / "out", label="lean")
    assert summary["path"] == "mine.json"
    assert summary["path_length_m"] == pytest.approx(6.0 + 20.0 * 0.3)
    assert summary["completed"] and not summary["failed"]   # ridden to the end of the open path
    assert summary["ride_time_s"] == pytest.approx(summary["path_length_m"] / 4.0, abs=0.3)


@pytest.mark.parametrize("command", [
    ["ride", "--policy", "lqr"],
    ["evaluate", "--policy", "lqr", "--speeds", "4", "--workers", "1", "--no-progress"],
    ["explain", "--policy", "lqr"],
    ["robustness", "--policy", "lqr", "--quick"],
])
def test_bad_path_file_is_reported_and_nothing_is_ridden(tmp_path, capsys, command):
    from whipple_rl.cli import main

    bad = write(tmp_path, "bad.json", {"elements": [{"type": "line", "length": 5.0}, {"type": "spiral"}]})
    out = tmp_path / "out"
    assert main(command + ["--path", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "elements[1]" in err and "'type'" in err
    assert not out.exists() or not any(out.iterdir())


def test_evaluate_on_a_path_file(tmp_path):
    from whipple_rl.evaluation.cli_evaluate import evaluate

    f = write(tmp_path, "short.csv", "x,y\n0,0\n5,0.2\n10,0\n")
    metrics = evaluate(["lqr"], "4", "benchmark,random", tmp_path / "ev", workers=1, progress=False,
                       path_file=str(f))
    assert metrics["paths"] == ["short"] and metrics["path_file"] == str(f)
    (row,) = metrics["results"]
    assert row["path"] == "short" and row["speed"] == 4.0 and not row["failed"] and row["mean_distance"] < 0.1
    assert (tmp_path / "ev" / "T_over_speed_short.png").is_file()


def test_explain_recorded_observations(tmp_path, capsys):
    from whipple_rl.cli import main
    from whipple_rl.explain.cli_explain import load_observations
    from whipple_rl.settings import feature_names

    names = feature_names("prop")
    rng = np.random.default_rng(0)
    X = rng.normal(0.0, 0.05, size=(12, len(names))).astype(np.float32)
    X[:, names.index("theta_F_rate")] = 4.0 / 0.35   # 4 m/s: inside the LQR's speed schedule
    np.save(tmp_path / "obs.npy", X)
    out = tmp_path / "ex"
    code = main(["explain", "--policy", "lqr", "--observations", str(tmp_path / "obs.npy"), "--max-evals", "40",
                 "--n-background", "6", "--out", str(out), "--json"])
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["n_observations"] == 12 and {r["feature"] for r in record["ranking"]} == set(names)
    assert (out / "shap_beeswarm.png").is_file()
    csv = tmp_path / "obs.csv"
    csv.write_text(",".join(names) + "\n" + "\n".join(",".join(f"{v:.5f}" for v in row) for row in X))
    np.testing.assert_allclose(load_observations(csv, names), X, atol=1e-5)
    csv.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="header"):
        load_observations(csv, names)
    np.save(tmp_path / "short.npy", X[:, :3])
    with pytest.raises(ValueError, match=r"short.npy.*shape"):
        load_observations(tmp_path / "short.npy", names)
