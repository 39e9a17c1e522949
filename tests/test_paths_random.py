"""Random paths: the paper's reset procedure (Table 4, Table 5 ranges), statistics, determinism."""
import math

import numpy as np
import pytest

from whipple_rl.paths import Arc, LaneChange, Line, PathRanges, random_path
from whipple_rl.paths.random_paths import MIN_RANDOM_PATH_LENGTH

TABLE5 = {  # part: (R, L_P, W_P)
    1: ((14, 14), (20, 22), (2, 2)),
    2: ((12, 14), (18, 22), (2, 4)),
    3: ((10, 14), (16, 22), (2, 6)),
    4: ((8, 14), (14, 22), (2, 8)),
}


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_ranges_for_part(k):
    r = PathRanges.for_part(k)
    R, LP, WP = TABLE5[k]
    assert r.arc_radius == R and r.lane_length == LP and r.lane_width == WP
    assert r.line_length == (5.0, 15.0)
    assert r.arc_angle == pytest.approx((math.pi / 4, math.pi / 2))
    assert r.mix == pytest.approx((0.4, 0.4, 0.2))


def test_ranges_lerp_and_bad_input():
    a, b = PathRanges.for_part(1), PathRanges.for_part(2)
    m = PathRanges.lerp(a, b, 0.5)
    assert m.arc_radius == pytest.approx((13.0, 14.0))
    assert m.lane_length == pytest.approx((19.0, 22.0))
    assert m.lane_width == pytest.approx((2.0, 3.0))
    assert PathRanges.lerp(a, b, 0.0) == a and PathRanges.lerp(a, b, 1.0) == b
    with pytest.raises(ValueError, match="frac"):
        PathRanges.lerp(a, b, 1.5)
    with pytest.raises(ValueError, match="part"):
        PathRanges.for_part(5)
    with pytest.raises(ValueError, match="arc_radius"):
        PathRanges(arc_radius=(0.0, 5.0))
    with pytest.raises(ValueError, match="lane_width"):
        PathRanges(lane_width=(3.0, 2.0))
    with pytest.raises(ValueError, match="line_length"):
        PathRanges(line_length=(float("nan"), 2.0))
    with pytest.raises(ValueError, match="mix"):
        PathRanges(mix=(0.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="min_length"):
        random_path(0, min_length=-1.0)
    with pytest.raises(ValueError, match="ranges"):
        random_path(0, ranges={"arc_radius": (8, 14)})


def _draw(part, n_elements, seed, **kw):
    rng = np.random.default_rng(seed)
    paths = []
    count = 0
    while count < n_elements:
        heading = rng.uniform(-math.pi, math.pi)
        p = random_path(rng, part=part, heading=heading, **kw)
        paths.append((heading, p))
        count += len(p.elements)
    return paths


def test_statistics_of_random_elements():
    paths = _draw(4, 10_000, seed=1)
    elems = [e for _, p in paths for e in p.elements]
    assert len(elems) >= 10_000
    n = len(elems)
    frac = {t: sum(isinstance(e, t) for e in elems) / n for t in (Arc, LaneChange, Line)}
    assert frac[Arc] == pytest.approx(0.4, abs=0.02)
    assert frac[LaneChange] == pytest.approx(0.4, abs=0.02)
    assert frac[Line] == pytest.approx(0.2, abs=0.02)
    for heading, p in paths:
        assert not isinstance(p.elements[0], Arc)
        dth = (p.start_heading - heading + math.pi) % (2 * math.pi) - math.pi
        assert abs(dth) <= math.radians(5.0) + 1e-12
        assert p.length >= MIN_RANDOM_PATH_LENGTH
    # signs with probability 1/2
    arcs = [e for e in elems if isinstance(e, Arc)]
    lanes = [e for e in elems if isinstance(e, LaneChange)]
    assert np.mean([e.radius > 0 for e in arcs]) == pytest.approx(0.5, abs=0.03)
    assert np.mean([e.width > 0 for e in lanes]) == pytest.approx(0.5, abs=0.03)
    # start tangents spread over the whole +-5 deg
    d = [((p.start_heading - h + math.pi) % (2 * math.pi) - math.pi) for h, p in paths]
    assert max(d) > math.radians(4.0) and min(d) < -math.radians(4.0)


@pytest.mark.parametrize("part", [1, 2, 3, 4])
def test_parameters_within_the_ranges_of_each_part(part):
    R, LP, WP = TABLE5[part]
    paths = _draw(part, 2_500, seed=10 + part, min_length=400.0)
    elems = [e for _, p in paths for e in p.elements]
    radii = np.array([abs(e.radius) for e in elems if isinstance(e, Arc)])
    angles = np.array([e.angle for e in elems if isinstance(e, Arc)])
    lines = np.array([e.length for e in elems if isinstance(e, Line)])
    lane_l = np.array([e.length for e in elems if isinstance(e, LaneChange)])
    lane_w = np.array([abs(e.width) for e in elems if isinstance(e, LaneChange)])
    for vals, (a, b) in [(radii, R), (angles, (math.pi / 4, math.pi / 2)), (lines, (5, 15)),
                         (lane_l, LP), (lane_w, WP)]:
        assert vals.min() >= a - 1e-12 and vals.max() <= b + 1e-12
        if b > a:   # the whole interval is used
            assert vals.min() < a + 0.05 * (b - a) and vals.max() > b - 0.05 * (b - a)


def test_interpolated_ranges_are_used():
    r = PathRanges.lerp(PathRanges.for_part(3), PathRanges.for_part(4), 0.5)
    p = random_path(3, ranges=r)
    radii = [abs(e.radius) for e in p.elements if isinstance(e, Arc)]
    assert min(radii) >= 9.0 - 1e-12


def test_determinism():
    a, b = random_path(42), random_path(42)
    assert a.elements == b.elements and a.start_heading == b.start_heading
    assert np.array_equal(a.position(np.linspace(0, a.length, 50)), b.position(np.linspace(0, b.length, 50)))
    c = random_path(43)
    assert c.elements != a.elements
    g1, g2 = np.random.default_rng(5), np.random.default_rng(5)
    assert random_path(g1, part=2).elements == random_path(g2, part=2).elements


def test_start_position_and_heading():
    p = random_path(0, start=(3.0, -4.0), heading=2.0)
    np.testing.assert_allclose(p.position(0.0), [3.0, -4.0])
    assert abs(p.heading(0.0) - 2.0) <= math.radians(5.0)
    q = random_path(0, heading=1.0, heading_tolerance=0.0)
    assert q.heading(0.0) == 1.0
