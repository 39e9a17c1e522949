"""The benchmark path: closed, its required segments, its published geometry; the bench section."""
import math
import pathlib

import numpy as np
import pytest

from whipple_rl.paths import (Arc, BENCHMARK_ELEMENTS, BENCHMARK_SEGMENTS, LaneChange, Line,
                              PathRanges, benchmark_path)

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_benchmark_path_is_closed():
    p = benchmark_path()
    assert p.closed
    np.testing.assert_allclose(p.position(0.0), [0.0, 0.0])
    assert p.heading(0.0) == 0.0
    # end pose through the last element, not through the closure flag
    k = len(p.elements) - 1
    s0, e = p.element_starts[k], p.elements[k]
    c, s = math.cos(p.heading(s0)), math.sin(p.heading(s0))
    loc = e.local_position(e.arc_length)
    end = p.position(s0) + np.array([c * loc[0] - s * loc[1], s * loc[0] + c * loc[1]])
    assert np.max(np.abs(end - p.start)) < 1e-9
    end_heading = p.heading(s0) + float(e.local_heading(e.arc_length))
    assert abs((end_heading - p.start_heading + math.pi) % (2 * math.pi) - math.pi) < 1e-9


def test_benchmark_path_has_the_papers_segments():
    els = BENCHMARK_ELEMENTS
    assert any(isinstance(e, Arc) and e.angle == pytest.approx(2 * math.pi) for e in els)       # full circle
    lanes = [e for e in els if isinstance(e, LaneChange)]
    assert len(lanes) == 2
    # the hard one is sharper than any lane change of the learning ranges (part 4 is the widest)
    r = PathRanges.for_part(4)
    learn = max(LaneChange(L, W).max_curvature
                for L in np.linspace(*r.lane_length, 9) for W in np.linspace(*r.lane_width, 13))
    hard = els[BENCHMARK_SEGMENTS["hard_lane_change"][0]]
    assert hard.max_curvature > 1.2 * learn and hard.length < r.lane_length[0]
    normal = els[BENCHMARK_SEGMENTS["lane_change"][0]]
    assert r.lane_length[0] <= normal.length <= r.lane_length[1]
    assert r.lane_width[0] <= abs(normal.width) <= r.lane_width[1]
    slalom = [els[i] for i in BENCHMARK_SEGMENTS["slalom"]]
    assert all(isinstance(e, Arc) for e in slalom) and len(slalom) >= 4
    signs = [np.sign(e.radius) for e in slalom]
    assert all(a != b for a, b in zip(signs, signs[1:]))                                      # alternating
    assert sum(math.copysign(e.angle, e.radius) for e in slalom) == pytest.approx(0.0, abs=1e-12)
    assert sum(isinstance(e, Line) and e.length == 5.0 for e in els) >= 4                    # a = 5 m
    for name, idx in BENCHMARK_SEGMENTS.items():
        assert all(0 <= i < len(els) for i in idx), name


def test_benchmark_geometry_is_the_published_one():
    """Pinned: changing the benchmark path changes every published benchmark result."""
    p = benchmark_path()
    assert len(p.elements) == 23
    assert p.length == pytest.approx(329.2412875752672, abs=1e-9)
    assert (ROOT / "docs" / "img" / "benchmark_path.png").is_file()
    assert "BENCHMARK_ELEMENTS" in (ROOT / "docs" / "paths.md").read_text()


def test_bench_section_quick():
    from whipple_rl.paths import bench

    out = bench.run(quick=True, context={"control_steps_per_s": 800.0})
    assert out["path_query_us"] > 0.0
    assert out["path_query_fraction"] == pytest.approx(out["path_query_us"] * 1e-6 * 800.0)
    assert "path_query_fraction" not in bench.run(quick=True)
