"""Path elements against closed-form geometry; arc-length parametrisation; bad input."""
import math

import numpy as np
import pytest

from whipple_rl.paths import Arc, LaneChange, Line, Path


def _simpson(f, a, b, n=20000):
    x = np.linspace(a, b, 2 * n + 1)
    y = f(x)
    h = (b - a) / (2 * n)
    return h / 3.0 * (y[0] + y[-1] + 4.0 * y[1:-1:2].sum() + 2.0 * y[2:-1:2].sum())


def _lane_poly(L, W):
    y = lambda x: W * (10 * (x / L) ** 3 - 15 * (x / L) ** 4 + 6 * (x / L) ** 5)  # noqa: E731
    dy = lambda x: W / L * 30 * (x / L) ** 2 * (1 - x / L) ** 2  # noqa: E731
    ddy = lambda x: W / L ** 2 * 60 * (x / L) * (1 - x / L) * (1 - 2 * x / L)  # noqa: E731
    return y, dy, ddy


def test_line_closed_form():
    e = Line(7.5)
    assert e.arc_length == 7.5 and e.end_pose == (7.5, 0.0, 0.0)
    u = np.linspace(0, 7.5, 11)
    np.testing.assert_allclose(e.local_position(u), np.stack([u, 0 * u], -1), atol=1e-15)
    np.testing.assert_allclose(e.local_heading(u), 0.0)
    np.testing.assert_allclose(e.local_curvature(u), 0.0)


@pytest.mark.parametrize("radius,angle", [(10.0, math.pi / 2), (-8.0, math.pi / 4), (14.0, 2 * math.pi),
                                          (-12.5, 1.3)])
def test_arc_closed_form(radius, angle):
    e = Arc(radius, angle)
    assert e.arc_length == pytest.approx(abs(radius) * angle, abs=1e-12)
    u = np.linspace(0.0, e.arc_length, 41)
    th = u / radius                               # signed heading change
    centre = np.array([0.0, radius])
    expected = centre + radius * np.stack([np.sin(th), -np.cos(th)], -1)
    np.testing.assert_allclose(e.local_position(u), expected, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(e.local_position(u) - centre).T), abs(radius), atol=1e-12)
    np.testing.assert_allclose(e.local_heading(u), th, atol=1e-14)
    np.testing.assert_allclose(e.local_curvature(u), 1.0 / radius)
    ex, ey, eth = e.end_pose
    assert eth == pytest.approx(math.copysign(angle, radius), abs=1e-15)
    np.testing.assert_allclose([ex, ey], expected[-1], atol=1e-12)


@pytest.mark.parametrize("L,W", [(14.0, 8.0), (22.0, -2.0), (10.0, 4.0), (18.0, -5.5)])
def test_lane_change_closed_form(L, W):
    e = LaneChange(L, W)
    y, dy, ddy = _lane_poly(L, W)
    speed = lambda x: np.sqrt(1.0 + dy(x) ** 2)  # noqa: E731
    assert e.arc_length == pytest.approx(_simpson(speed, 0.0, L), abs=1e-10)
    assert e.arc_length > L
    assert e.end_pose == pytest.approx((L, W, 0.0), abs=1e-12)
    u = np.linspace(0.0, e.arc_length, 23)
    xy = e.local_position(u)
    x = xy[:, 0]
    np.testing.assert_allclose(xy[:, 1], y(x), atol=1e-12)                   # on the polynomial
    for ui, xi in zip(u[1:-1:3], x[1:-1:3]):                                   # u is the arc length
        assert _simpson(speed, 0.0, xi, 4000) == pytest.approx(ui, abs=1e-9)
    np.testing.assert_allclose(e.local_heading(u), np.arctan(dy(x)), atol=1e-12)
    np.testing.assert_allclose(e.local_curvature(u), ddy(x) / (1 + dy(x) ** 2) ** 1.5, atol=1e-12)
    # zero slope and zero curvature at both ends
    np.testing.assert_allclose(e.local_heading([0.0, e.arc_length]), 0.0, atol=1e-14)
    np.testing.assert_allclose(e.local_curvature([0.0, e.arc_length]), 0.0, atol=1e-14)
    assert e.max_slope == pytest.approx(np.max(np.abs(dy(np.linspace(0, L, 10001)))), rel=1e-6)
    k = np.abs(ddy(np.linspace(0, L, 20001)) / (1 + dy(np.linspace(0, L, 20001)) ** 2) ** 1.5)
    assert e.max_curvature >= k.max() - 1e-6


@pytest.mark.parametrize("elem", [Line(5.0), Arc(-9.0, 2.0), LaneChange(14.0, 8.0), LaneChange(10.0, -4.0)])
def test_unit_speed_parametrisation(elem):
    """|dP/du| = 1 (arc length) and scalar and vectorised evaluations agree."""
    u = np.linspace(1e-3, elem.arc_length - 1e-3, 200)
    h = 1e-5
    d = (elem.local_position(u + h) - elem.local_position(u - h)) / (2 * h)
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), 1.0, atol=1e-7)
    for ui in u[::17]:
        assert elem._xy(float(ui)) == pytest.approx(tuple(elem.local_position(ui)), abs=1e-12)
        assert elem._theta(float(ui)) == pytest.approx(float(elem.local_heading(ui)), abs=1e-12)
        assert elem._kappa(float(ui)) == pytest.approx(float(elem.local_curvature(ui)), abs=1e-12)


def test_elements_equal_and_hashable():
    assert LaneChange(14.0, 2.0) == LaneChange(14.0, 2.0)
    assert Arc(10.0, 1.0) != Arc(-10.0, 1.0)
    assert len({Line(5.0), Line(5.0), Arc(8.0, 1.0)}) == 2


@pytest.mark.parametrize("make,name", [
    (lambda: Line(0.0), "length"), (lambda: Line(-1.0), "length"), (lambda: Line(float("nan")), "length"),
    (lambda: Line(float("inf")), "length"), (lambda: Line("a"), "length"),
    (lambda: Arc(0.0, 1.0), "radius"), (lambda: Arc(float("nan"), 1.0), "radius"),
    (lambda: Arc(10.0, 0.0), "angle"), (lambda: Arc(10.0, -1.0), "angle"), (lambda: Arc(-10.0, float("nan")), "angle"),
    (lambda: LaneChange(0.0, 2.0), "length"), (lambda: LaneChange(-3.0, 2.0), "length"),
    (lambda: LaneChange(14.0, float("nan")), "width"), (lambda: LaneChange(float("nan"), 2.0), "length"),
])
def test_bad_element_input(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_elements_in_a_path_keep_arc_length():
    elems = [Line(3.0), Arc(5.0, 1.0), LaneChange(12.0, -3.0)]
    p = Path.from_elements(elems)
    assert p.length == pytest.approx(sum(e.arc_length for e in elems), abs=1e-12)
    np.testing.assert_allclose(p.element_starts, np.concatenate([[0], np.cumsum([e.arc_length for e in elems])[:-1]]))
