"""Rides with hand-written policies and the LQR baseline on short paths (a few hundred control steps)."""
import math

import numpy as np
import pytest

from whipple_rl.evaluation.rides import ride
from whipple_rl.evaluation.simple_policy import ConstantSteerPolicy, SteerIntoLeanPolicy
from whipple_rl.paths import Arc, Line, Path


@pytest.fixture(scope="module")
def straight():
    return Path([Line(40.0)])


def test_hands_off_in_the_self_stable_range_stays_on_a_straight_path(straight):
    r = ride(ConstantSteerPolicy(0.0), straight, 5.0)
    assert not r.failed and r.failure_reason == "" and r.completed
    # rode to the end of the open path: P_P0 reached s = 40 m in about 40 m / 5 m/s
    assert r.s[-1] == pytest.approx(40.0, abs=0.3)
    assert r.t[-1] == pytest.approx(8.0, abs=0.2)
    assert r.steps == len(r.t) - 1 and r.q.shape == (len(r.t), 10) and r.P.shape == (len(r.t), 2)
    assert r.max_distance < 1e-3          # the reference configuration starts on the path, upright
    np.testing.assert_allclose(r.speed, np.hypot(*np.diff(r.P[[0, -1]], axis=0)[0]) / r.t[-1], rtol=0.02)


def test_distances_are_the_lateral_offsets_on_a_straight_path(straight):
    """On the line y = 0 the distance t0 = d(P, P_P0) is |y_P|; mean/max are over all samples."""
    policy = SteerIntoLeanPolicy(k_path=0.0)   # keeps upright, ignores the path: it drifts sideways
    r = ride(policy, straight, 6.0, duration=4.0)
    assert not r.failed and r.completed and r.steps == 80
    np.testing.assert_allclose(r.t0, np.abs(r.P[:, 1]), atol=1e-4)
    assert r.mean_distance == pytest.approx(float(np.mean(r.t0)))
    assert r.max_distance == pytest.approx(float(np.max(r.t0)))
    assert np.isnan(r.action[-1]) and np.all(np.isfinite(r.action[:-1]))


def test_steering_hard_fails_with_the_right_reason(straight):
    r = ride(ConstantSteerPolicy(0.6), straight, 4.0)
    assert r.failed and not r.completed
    roll_out = abs(r.roll[-1]) > math.radians(45.0)
    far = r.t0[-1] > 3.5
    assert r.failure_reason == ("roll" if roll_out else "distance" if far else "solver")
    assert roll_out or far
    assert r.t[-1] < 8.0


def test_lqr_goes_once_around_a_closed_path():
    stadium = Path([Line(10.0), Arc(10.0, math.pi), Line(10.0), Arc(10.0, math.pi)])
    assert stadium.closed
    r = ride("lqr", stadium, 6.0)
    assert not r.failed and r.completed
    assert r.s[-1] == pytest.approx(stadium.length, abs=0.5)      # unwrapped over the start
    assert r.t[-1] == pytest.approx(stadium.length / 6.0, rel=0.05)
    assert np.all(np.diff(r.s) > 0)
    assert r.max_distance < 0.5 and r.mean_distance < 0.2
    assert np.linalg.norm(r.P[-1] - r.P[0]) < 0.8                 # back at the start


def test_bad_input(straight):
    p = ConstantSteerPolicy(0.0)
    for bad in (0.0, -1.0, 10.5, float("nan"), "fast"):
        with pytest.raises(ValueError, match="speed"):
            ride(p, straight, bad)
    with pytest.raises(ValueError, match="duration"):
        ride(p, straight, 4.0, duration=-1.0)
    with pytest.raises(ValueError, match="path"):
        ride(p, "nowhere", 4.0)
    with pytest.raises(ValueError, match="alt1"):
        ride(p, straight, 4.0, settings="alt1")   # prop layout (16) vs alt1 layout (15)


def test_an_open_path_whose_float32_length_rounds_down_still_ends():
    # float32(45.7079...) < 45.7079...: the end check must not need the exact length
    path = Path([Arc(10.0, math.pi / 2), Line(30.0)])
    assert float(np.float32(path.length)) < path.length
    r = ride("lqr", path, 4.0)
    assert r.completed and not r.failed
    assert r.t[-1] < path.length / 4.0 * 1.1


def test_segment_metrics_of_a_ride(tmp_path):
    """On the benchmark path the rows are its named segments plus the straights; elsewhere element kinds."""
    from whipple_rl.paths import BENCHMARK_SEGMENTS

    r = ride("lqr", "benchmark", 5.0, until_s=45.0)   # start straight, lane change, straight, into the slalom
    rows = {m.segment: m for m in r.segment_metrics()}
    assert list(rows) == list(BENCHMARK_SEGMENTS) + ["other"]
    idx = r.element_index()
    assert idx[0] == 0 and set(idx.tolist()) <= {0, 1, 2, 3, 4}
    lane = r.t0[idx == 1]
    assert rows["lane_change"].samples == len(lane) > 50        # 20 m at 5 m/s = 80 control steps
    assert rows["lane_change"].mean_distance == pytest.approx(float(lane.mean()))
    assert rows["full_circle"].samples == 0 and rows["corners"].samples == 0
    assert sum(m.samples for m in rows.values()) == len(r.t0)
    assert sum(m.distance_share for m in rows.values()) == pytest.approx(1.0)
    from PIL import Image

    from whipple_rl.evaluation.figures import plot_distance_by_segment

    png = plot_distance_by_segment(r, tmp_path / "segments.png")
    with Image.open(png) as im:
        assert im.size[0] > 500 and im.size[1] > 400

    path = Path([Line(10.0), Arc(20.0, 0.5), Line(10.0)])
    r2 = ride("lqr", path, 5.0)
    kinds = r2.segment_metrics()
    assert [m.segment for m in kinds] == ["line", "arc"]          # both lines in one row, no rest row
    assert kinds[0].samples + kinds[1].samples == len(r2.t0)
    line, arc = kinds
    assert arc.samples > 0 and line.samples > arc.samples    # 20 m of line, 10 m of arc
    with pytest.raises(ValueError, match="no path"):
        from dataclasses import replace

        replace(r, path=None).segment_metrics()


def test_worker_policy_loads_a_named_policy_once_per_process():
    from whipple_rl.evaluation.sweeps import worker_policy

    first = worker_policy("lqr", "prop")
    assert worker_policy("lqr", "prop") is first
    assert first.settings == "prop"
    assert worker_policy("lqr", "rel") is not first
