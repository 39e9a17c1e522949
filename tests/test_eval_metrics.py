"""Metrics arithmetic on synthetic data."""
import numpy as np
import pytest

from whipple_rl.evaluation.metrics import (DEFAULT_SPEEDS, aggregate_T, check_speed, distance_metrics,
                                           failure_reason, parse_speeds, policy_summary,
                                           segment_metrics)


def test_distance_metrics():
    mean, mx = distance_metrics([0.0, 0.1, 0.2, 0.5])
    assert mean == pytest.approx(0.2) and mx == pytest.approx(0.5)
    with pytest.raises(ValueError):
        distance_metrics([])
    with pytest.raises(ValueError):
        distance_metrics([0.1, np.nan])


def test_failure_reason():
    assert failure_reason(0.1, 0.2) == ""
    assert failure_reason(np.radians(46), 0.2) == "roll"
    assert failure_reason(-np.radians(46), 4.0) == "roll"
    assert failure_reason(0.0, 3.6) == "distance"
    assert failure_reason(0.0, 0.0, solver_ok=False, solver_message="newton").startswith("solver")


def _rows():
    rows = []
    for policy, offset in (("a", 0.0), ("b", 0.2)):
        for v in (2.0, 4.0):
            rows.append({"path": "benchmark", "speed": v, "policy": policy, "mean_distance": 0.1 * v + offset,
                         "max_distance": 0.5 * v + offset, "failed": policy == "b" and v == 2.0})
    # two random rides of agent a at 2 m/s: averaged per agent first
    rows.append({"path": "random", "speed": 2.0, "policy": "a", "mean_distance": 0.1, "max_distance": 0.3, "failed": False})
    rows.append({"path": "random", "speed": 2.0, "policy": "a", "mean_distance": 0.3, "max_distance": 0.9, "failed": False})
    rows.append({"path": "random", "speed": 2.0, "policy": "b", "mean_distance": 0.5, "max_distance": 0.6, "failed": False})
    return rows


def test_aggregate_T():
    agg = {(a.path, a.speed): a for a in aggregate_T(_rows())}
    b2 = agg[("benchmark", 2.0)]
    assert b2.T == pytest.approx((0.2 + 0.4) / 2) and b2.max_distance == pytest.approx(1.2)
    assert b2.n_agents == 2 and b2.n_failed == 1 and b2.failed
    b4 = agg[("benchmark", 4.0)]
    assert b4.T == pytest.approx((0.4 + 0.6) / 2) and not b4.failed
    r2 = agg[("random", 2.0)]
    assert r2.T == pytest.approx((0.2 + 0.5) / 2) and r2.max_distance == pytest.approx(0.9)
    only_a = aggregate_T(_rows(), policies=["a"])
    assert all(a.n_agents == 1 and not a.failed for a in only_a)
    assert [(a.path, a.speed) for a in aggregate_T(_rows())] == sorted(agg)


def test_policy_summary():
    summ = {(s["policy"], s["path"]): s for s in policy_summary(_rows())}
    b = summ[("b", "benchmark")]
    assert b["failed_rides"] == 1 and b["rides"] == 2
    assert b["max_mean_distance"] == pytest.approx(0.6) and b["speed_of_max_mean_distance"] == 4.0


def test_parse_speeds():
    assert parse_speeds("2:7:0.25") == list(DEFAULT_SPEEDS)
    assert len(DEFAULT_SPEEDS) == 21 and DEFAULT_SPEEDS[0] == 2.0 and DEFAULT_SPEEDS[-1] == 7.0
    assert parse_speeds("2,4.25,7") == [2.0, 4.25, 7.0]
    assert parse_speeds([3, 4]) == [3.0, 4.0]
    assert parse_speeds("4") == [4.0]
    for bad in ("", "2:7", "2:x:1", "2,,3", "a,b", "2:7:0", "7:2:0.5", "0,2", "2,10.5", "-1", "nan", "inf"):
        with pytest.raises(ValueError, match="speed"):
            parse_speeds(bad)
    with pytest.raises(ValueError):
        check_speed(0.0)
    assert check_speed(10.0) == 10.0


def test_segment_metrics_by_hand():
    d = [0.1, 0.3, 0.2, 0.0, 0.4, 1.0]
    el = [0, 1, 1, 2, 3, 5]
    rows = segment_metrics(d, el, {"bend": (1,), "pair": (2, 3)})
    assert [r.segment for r in rows] == ["bend", "pair", "other"]
    bend, pair, other = rows
    assert bend.samples == 2 and bend.mean_distance == pytest.approx(0.25) and bend.max_distance == pytest.approx(0.3)
    assert pair.samples == 2 and pair.mean_distance == pytest.approx(0.2) and pair.max_distance == pytest.approx(0.4)
    assert other.samples == 2 and other.mean_distance == pytest.approx(0.55)   # elements 0 and 5
    assert bend.time_share == pytest.approx(2 / 6)
    assert bend.distance_share == pytest.approx(0.5 / 2.0) and other.distance_share == pytest.approx(1.1 / 2.0)
    assert sum(r.time_share for r in rows) == pytest.approx(1.0)
    assert sum(r.distance_share for r in rows) == pytest.approx(1.0)
    # no rest row; a segment the ride never reached
    rows = segment_metrics(d, el, {"bend": (1,), "never": (9,)}, rest=None)
    assert [r.segment for r in rows] == ["bend", "never"]
    assert rows[1].samples == 0 and np.isnan(rows[1].mean_distance) and rows[1].distance_share == 0.0
    assert rows[1].as_dict()["segment"] == "never"


def test_segment_metrics_bad_input():
    with pytest.raises(ValueError, match="same length"):
        segment_metrics([0.1, 0.2], [0], {"a": (0,)})
    with pytest.raises(ValueError, match="two segments"):
        segment_metrics([0.1], [0], {"a": (0, 1), "b": (1,)})
    with pytest.raises(ValueError, match="finite"):
        segment_metrics([np.nan], [0], {"a": (0,)})
    with pytest.raises(ValueError, match="integers"):
        segment_metrics([0.1], [0.5], {"a": (0,)})
    with pytest.raises(ValueError, match="rest"):
        segment_metrics([0.1], [0], {"other": (0,)})
