"""Path chaining, nearest point (project), preview, waypoint paths, plotting, bad input."""
import io
import math

import numpy as np
import pytest

from whipple_rl.paths import (Arc, LaneChange, Line, Path, benchmark_path, plot_path, preview,
                              preview_points, random_path)

MIXED = [Line(10.0), Arc(10.0, math.pi / 2), LaneChange(20.0, 3.0), Arc(-8.0, 2 * math.pi),
         LaneChange(14.0, -8.0), Line(5.0), Arc(12.0, 1.0)]


def _paths():
    return {
        "mixed": Path.from_elements(MIXED, start=(1.0, -2.0), heading=0.3),
        "random": random_path(7, part=4, min_length=300.0),
        "benchmark": benchmark_path(),
        "waypoints": Path.from_waypoints([[0, 0], [12, 3], [20, -4], [31, 0], [35, 12], [30, 20]]),
    }


def _left_limit(path, k):
    """Pose at the end of element k-1 evaluated through that element (not through the chaining)."""
    s0 = path.element_starts[k - 1]
    e = path.elements[k - 1]
    p0, th0 = path.position(s0), path.heading(s0)
    c, s = math.cos(th0), math.sin(th0)
    loc = e.local_position(e.arc_length)
    return (p0 + np.array([c * loc[0] - s * loc[1], s * loc[0] + c * loc[1]]),
            th0 + float(e.local_heading(e.arc_length)))


@pytest.mark.parametrize("name", ["mixed", "random", "benchmark", "waypoints"])
def test_continuity_at_joints(name):
    path = _paths()[name]
    for k in range(1, len(path.elements)):
        p_left, th_left = _left_limit(path, k)
        s = path.element_starts[k]
        assert np.max(np.abs(p_left - path.position(s))) < 1e-9
        assert abs(th_left - path.heading(s)) < 1e-9
    assert path.length == pytest.approx(sum(e.arc_length for e in path.elements), abs=1e-9)


def test_positions_scalar_and_vectorised_agree():
    path = _paths()["mixed"]
    s = np.linspace(-3.0, path.length + 3.0, 303)
    xy = path.position(s)
    for si, p in zip(s[::7], xy[::7]):
        np.testing.assert_allclose(path.position(float(si)), p, atol=1e-12)
    assert path.position(s.reshape(3, -1)).shape == (3, 101, 2)


def _brute(path, q, lo, hi, n=40001):
    if not path.closed:
        lo, hi = max(lo, 0.0), min(hi, path.length)
    ss = np.linspace(lo, hi, n)
    d = np.hypot(*(path.position(ss) - q).T)
    i = int(np.argmin(d))
    # refine the brute-force minimum on a fine grid around the best sample
    ss2 = np.linspace(ss[max(i - 1, 0)], ss[min(i + 1, len(ss) - 1)], 4001)
    d2 = np.hypot(*(path.position(ss2) - q).T)
    return float(ss2[np.argmin(d2)]), float(d2.min())


@pytest.mark.parametrize("name", ["mixed", "random", "benchmark", "waypoints"])
def test_project_with_hint_matches_brute_force(name):
    path = _paths()[name]
    rng = np.random.default_rng(11)
    # random points near the path, and points at every element joint
    s_true = np.concatenate([rng.uniform(0, path.length, 60), path.element_starts,
                             path.element_starts + 1e-7])
    for st in s_true:
        th = path.heading(st)
        q = path.position(st) + rng.uniform(-2.0, 2.0) * np.array([-math.sin(th), math.cos(th)])
        q = q + rng.normal(0, 0.2, 2)
        hint = st + rng.uniform(-0.5, 0.5)
        s = path.project(q, s_hint=hint)
        assert (0.0 <= s < path.length) if path.closed else (0.0 <= s <= path.length)
        _, d_brute = _brute(path, q, hint - 5.0, hint + 5.0)
        d = float(np.hypot(*(path.position(s) - q)))
        assert d <= d_brute + 1e-6
        assert d >= d_brute - 1e-6


@pytest.mark.parametrize("name", ["mixed", "benchmark", "waypoints"])
def test_project_global_matches_brute_force(name):
    path = _paths()[name]
    rng = np.random.default_rng(5)
    lo, hi = path.sample(1.0).min(0) - 10, path.sample(1.0).max(0) + 10
    for _ in range(25):
        q = rng.uniform(lo, hi)
        s = path.project(q)
        _, d_brute = _brute(path, q, 0.0, path.length, 200001)
        assert float(np.hypot(*(path.position(s) - q))) == pytest.approx(d_brute, abs=1e-6)


def test_full_circle_never_snaps_to_the_other_pass():
    """The benchmark's full circle starts and ends at the same point: the hint decides."""
    path = benchmark_path()
    k = next(i for i, e in enumerate(path.elements) if isinstance(e, Arc) and e.angle >= 2 * math.pi - 1e-12)
    s_in = path.element_starts[k]
    s_out = s_in + path.elements[k].arc_length
    for ds in (-0.3, 0.0, 0.3):
        q = path.position(s_in + ds) + np.array([0.05, 0.0])
        assert abs(path.project(q, s_hint=s_in + ds - 0.35) - (s_in + ds)) < 0.1   # arriving
    for ds in (-0.3, 0.0, 0.3):
        q = path.position(s_out + ds) + np.array([0.05, 0.0])
        assert abs(path.project(q, s_hint=s_out + ds - 0.35) - (s_out + ds)) < 0.1  # leaving
    # ride once around the circle with tracking: s increases monotonically through the whole circle
    s = s_in - 1.0
    track = []
    for st in np.arange(s_in - 1.0, s_out + 1.0, 0.35):
        q = path.position(st) + 0.3 * np.array([1.0, 0.0])
        s = path.project(q, s_hint=s)
        track.append(s)
    assert np.all(np.diff(track) > 0.0)
    assert track[-1] > s_out


def test_self_crossing_path_follows_the_hint():
    # line along +x, 270 deg left arc, line down across the first line at x = 24
    path = Path.from_elements([Line(30.0), Arc(6.0, 1.5 * math.pi), Line(30.0)])
    s2 = 30.0 + 6.0 * 1.5 * math.pi + 6.0              # the second pass over (24, 0)
    q = np.array([24.2, 0.1])
    assert path.project(q, s_hint=23.0) == pytest.approx(24.2, abs=1e-9)
    assert path.project(q, s_hint=s2 + 1.0) == pytest.approx(s2 - 0.1, abs=1e-9)   # heading -y there


def test_far_point_gets_the_global_nearest_point():
    path = Path.from_elements([Line(50.0), Arc(10.0, math.pi), Line(50.0)])   # a hairpin
    q = np.array([25.0, -40.0])                    # far below the first straight
    assert path.project(q, s_hint=120.0) == pytest.approx(25.0, abs=1e-9)
    assert path.project(q) == pytest.approx(25.0, abs=1e-9)
    q = np.array([80.0, 10.0])                     # beyond the bend, nearest: the arc's apex
    s = path.project(q, s_hint=3.0)
    assert s == pytest.approx(50.0 + 5.0 * math.pi, abs=1e-9)


def test_global_search_near_the_start_stays_local_and_exact():
    """At a reset the rider is at the start of a fresh 1000 m path: the global search must not
    compute the whole path (cost), and must still be exact."""
    path = random_path(21)
    q = path.position(3.0) + np.array([0.3, -0.4])
    s = path.project(q)
    assert sum(path._block_done) < len(path._block_done) // 4
    _, d_brute = _brute(path, q, 0.0, path.length, 400001)
    assert float(np.hypot(*(path.position(s) - q))) == pytest.approx(d_brute, abs=1e-6)


def test_hint_window_follows_a_rider_that_moved_far():
    path = random_path(3, min_length=300.0)
    st = 150.0
    q = path.position(st)
    assert path.project(q, s_hint=st - 12.0) == pytest.approx(st, abs=1e-6)


def test_project_vectorised():
    path = _paths()["mixed"]
    q = path.position(np.array([3.0, 20.0, 50.0])) + 0.3
    s = path.project(q)
    np.testing.assert_allclose(s, [path.project(p) for p in q])
    hints = [3.0, 20.0, 50.0]
    np.testing.assert_allclose(path.project(q, s_hint=hints), [path.project(p, s_hint=h) for p, h in zip(q, hints)])


def test_open_path_extrapolates_straight():
    path = Path.from_elements([Arc(10.0, math.pi / 2)])         # ends at (10, 10) heading up
    np.testing.assert_allclose(path.position(path.length + 3.0), [10.0, 13.0], atol=1e-12)
    np.testing.assert_allclose(path.position(-2.0), [-2.0, 0.0], atol=1e-12)
    assert path.heading(path.length + 3.0) == pytest.approx(math.pi / 2)
    assert path.curvature(path.length + 3.0) == 0.0
    assert path.project([10.0, 20.0]) == pytest.approx(path.length)  # nearest point of the path itself


def test_preview_on_a_straight_line():
    path = Path.from_elements([Line(100.0)])
    P = np.array([10.0, 1.0])
    s0 = path.project(P)
    assert s0 == pytest.approx(10.0)
    np.testing.assert_allclose(preview(path, s0, P, 0.0, 2.0), [-1.0] * 5)
    yaw = 0.1
    expected = [-(2.0 * k) * math.sin(yaw) - 1.0 * math.cos(yaw) for k in range(5)]
    np.testing.assert_allclose(preview(path, s0, P, yaw, 2.0), expected, atol=1e-14)
    # past the end: straight along the end tangent
    np.testing.assert_allclose(preview(path, 99.0, [99.0, 0.0], 0.0, 5.0, n=3), 0.0, atol=1e-14)


def test_preview_on_a_circle():
    R, d, ds = 10.0, 0.5, 2.0
    path = Path.from_elements([Arc(R, 2 * math.pi)])
    assert path.closed
    P = np.array([0.0, -d])                               # outside the circle, below the start
    s0 = path.project(P, s_hint=0.2)
    assert s0 == pytest.approx(0.0, abs=1e-9) or s0 == pytest.approx(path.length, abs=1e-9)
    t = preview(path, s0, P, 0.0, ds)
    expected = [R * (1 - math.cos(k * ds / R)) + d for k in range(5)]
    np.testing.assert_allclose(t, expected, atol=1e-12)
    # yaw pi/2 at the circle's rightmost point (R, R), rider 0.5 m outside
    P = np.array([R + d, R])
    s0 = path.project(P, s_hint=R * math.pi / 2)
    assert s0 == pytest.approx(R * math.pi / 2, abs=1e-9)
    t = preview(path, s0, P, math.pi / 2, ds, n=4)
    # y-axis of the C-frame is (-1, 0): t_k = -(x_k - x_P)
    expected = [-(R * math.cos(k * ds / R) - (R + d)) for k in range(5)]
    np.testing.assert_allclose(t, expected, atol=1e-12)
    # closed: the preview wraps over the start
    pts = preview_points(path, path.length - 1.0, 2.0, n=2)
    np.testing.assert_allclose(pts[1], path.position(1.0), atol=1e-12)


def test_from_waypoints_passes_through_points():
    pts = np.array([[0, 0], [12, 3], [20, -4], [31, 0], [35, 12], [30, 20]], float)
    path = Path.from_waypoints(pts)
    np.testing.assert_allclose(path.position(path.element_starts), pts[:-1], atol=1e-9)
    np.testing.assert_allclose(path.position(path.length), pts[-1], atol=1e-9)
    assert not path.closed
    ring = Path.from_waypoints([[0, 0], [20, 0], [25, 15], [0, 20]], closed=True)
    assert ring.closed
    np.testing.assert_allclose(ring.end, ring.start, atol=1e-9)
    # C2 for the periodic spline: curvature continuous at the joints too
    for s in ring.element_starts[1:]:
        assert ring.curvature(s - 1e-7) == pytest.approx(ring.curvature(s + 1e-7), abs=1e-5)
    two = Path.from_waypoints([[1, 1], [4, 5]])
    assert two.length == pytest.approx(5.0, abs=1e-9)
    assert two.curvature(2.0) == pytest.approx(0.0, abs=1e-12)


def test_waypoint_heading_is_unwrapped():
    pts = [[10 * math.cos(a), 10 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 13)[:-1]]
    ring = Path.from_waypoints(pts, closed=True)
    s = np.linspace(0.0, ring.length, 3001)
    h = ring.heading(s[:-1])
    assert np.max(np.abs(np.diff(h))) < 0.01
    assert ring.end_heading - ring.start_heading == pytest.approx(2 * math.pi, abs=1e-9)
    assert ring.length == pytest.approx(2 * math.pi * 10, rel=2e-3)
    np.testing.assert_allclose(ring.curvature(s), 0.1, rtol=0.05)
    # one span turning by more than 180 deg keeps a continuous heading
    hook = Path.from_waypoints([[0, 0], [10, 0], [10.5, 1], [9.5, 1], [20, 0]])
    h = hook.heading(np.linspace(0, hook.length, 4001))
    assert np.max(np.abs(np.diff(h))) < 0.5


def test_extended_path():
    a = Path.from_elements([Line(5.0), Arc(10.0, 1.0)], start=(1.0, 2.0), heading=0.5)
    b = a.extended([LaneChange(14.0, 2.0)])
    assert b.length == pytest.approx(a.length + b.elements[-1].arc_length)
    np.testing.assert_allclose(b.position(np.linspace(0, a.length, 9)), a.position(np.linspace(0, a.length, 9)))
    with pytest.raises(ValueError, match="closed"):
        benchmark_path().extended([Line(1.0)])


def test_sample_and_plot():
    path = benchmark_path()
    xy = path.sample(0.5)
    assert np.max(np.hypot(*np.diff(xy, axis=0).T)) <= 0.5 + 1e-9
    np.testing.assert_allclose(xy[0], xy[-1], atol=1e-9)
    ax = plot_path(path, preview_points=preview_points(path, 10.0, 2.0))
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png")
    assert buf.tell() > 1000


@pytest.mark.parametrize("call,name", [
    (lambda p: p.project([float("nan"), 0.0]), "point"),
    (lambda p: p.project([1.0, 2.0, 3.0]), "point"),
    (lambda p: p.project([1.0, 0.0], s_hint=float("nan")), "s_hint"),
    (lambda p: p.project([1.0, 0.0], s_hint=1.0, window=0.0), "window"),
    (lambda p: p.position(float("nan")), "s"),
    (lambda p: p.heading(np.array([0.0, np.inf])), "s"),
    (lambda p: p.sample(0.0), "ds"),
    (lambda p: preview(p, 0.0, [np.nan, 0.0], 0.0, 2.0), "rear_contact"),
    (lambda p: preview(p, 0.0, [0.0, 0.0], 0.0, -1.0), "spacing"),
    (lambda p: Path.from_elements([]), "elements"),
    (lambda p: Path.from_elements([Line(1.0), "arc"]), "elements"),
    (lambda p: Path.from_elements([Line(1.0)], start=(np.nan, 0.0)), "start"),
    (lambda p: Path.from_elements([Line(1.0)], heading=np.nan), "heading"),
    (lambda p: Path.from_elements([Line(1.0)], closed=True), "closed"),
    (lambda p: Path.from_waypoints([[0.0, 0.0]]), "xy"),
    (lambda p: Path.from_waypoints([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [2.0, 0.0]]), "xy"),
    (lambda p: Path.from_waypoints([[0.0, 0.0], [np.nan, 1.0]]), "xy"),
    (lambda p: Path.from_waypoints([0.0, 1.0, 2.0]), "xy"),
])
def test_bad_input(call, name):
    path = Path.from_elements([Line(10.0)])
    with pytest.raises(ValueError, match=name):
        call(path)
