"""The benchmark path (paper section 3.1, fig. 4 right; ours, fixed): part of the published results.

A closed counter-clockwise loop, start (0, 0) with heading 0 (along +x), with straight elements
a = 5 m, a lane change, a slalom, four corners of different radii, a full circle, a 'hard' lane change
(sharper than every lane change of the learning ranges and shorter than any of them) and an S-bend.
The two long straights close the loop exactly; their lengths are closed-form
(60 - 12 sqrt 2 m and 38.5 - 12 sqrt 2 m). Do not change this list: results depend on it
(docs/paths.md shows it and its figure, docs/img/benchmark_path.png).
"""
from __future__ import annotations

import math

from .elements import Arc, LaneChange, Line
from .path import Path

__all__ = ["BENCHMARK_A", "BENCHMARK_ELEMENTS", "BENCHMARK_SEGMENTS", "benchmark_path"]

#: The straight-element length a of the benchmark path (m), as in the paper.
BENCHMARK_A = 5.0

_a = BENCHMARK_A
_pi = math.pi
_SQ2 = math.sqrt(2.0)

#: The benchmark path's elements, in order (start (0, 0), heading 0).
BENCHMARK_ELEMENTS = (
    # bottom side, heading 0 (+x)
    Line(2 * _a),                  # 0  start straight, 10 m
    LaneChange(20.0, 3.5),         # 1  lane change, 3.5 m to the left over 20 m (inside the learning ranges)
    Line(_a),                      # 2
    Arc(10.0, _pi / 6),            # 3  slalom: R = 10 m, +30, -60, +60, -60, +30 deg;
    Arc(-10.0, _pi / 3),           # 4    net heading change 0, net lateral offset 0,
    Arc(10.0, _pi / 3),            # 5    lateral amplitude 10 (1 - cos 30 deg) = 1.34 m,
    Arc(-10.0, _pi / 3),           # 6    40 m along x
    Arc(10.0, _pi / 6),            # 7
    Line(_a),                      # 8
    Arc(12.0, _pi / 2),            # 9  left corner R = 12 m -> heading 90 deg
    # right side, heading 90 deg (+y)
    Line(_a),                      # 10
    Arc(-10.0, 2 * _pi),           # 11 full circle to the right (outside the loop), R = 10 m
    Line(_a),                      # 12
    Arc(8.0, _pi / 2),             # 13 left corner R = 8 m (the smallest learning radius) -> heading 180 deg
    # top side, heading 180 deg (-x)
    Line(_a),                      # 14
    LaneChange(10.0, -5.0),        # 15 hard lane change: a = 5 m to the right over 2a = 10 m
    Line(_a),                      # 16
    Arc(-12.0, _pi / 4),           # 17 S-bend: right 45 deg, left 45 deg (R = 12 m)
    Arc(12.0, _pi / 4),            # 18
    Line(60.0 - 12.0 * _SQ2),      # 19 closing straight in x (43.03 m)
    Arc(14.0, _pi / 2),            # 20 left corner R = 14 m -> heading 270 deg
    # left side, heading 270 deg (-y)
    Line(38.5 - 12.0 * _SQ2),      # 21 closing straight in y (21.53 m)
    Arc(10.0, _pi / 2),            # 22 left corner R = 10 m -> heading 360 deg, back at (0, 0)
)

#: Indices into BENCHMARK_ELEMENTS of the named segments (for evaluation by segment).
BENCHMARK_SEGMENTS = {
    "lane_change": (1,),
    "slalom": (3, 4, 5, 6, 7),
    "corners": (9, 13, 20, 22),
    "full_circle": (11,),
    "hard_lane_change": (15,),
    "s_bend": (17, 18),
}


def benchmark_path() -> Path:
    """The closed benchmark path (start (0, 0), heading 0; length about 327.7 m)."""
    return Path.from_elements(BENCHMARK_ELEMENTS, start=(0.0, 0.0), heading=0.0, closed=True)
