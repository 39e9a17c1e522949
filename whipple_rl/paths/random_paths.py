"""Random learning paths: the paper's reset procedure (section 4.1, Table 4) with the curriculum
ranges of Table 5 (section 4.3)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Optional, Tuple, Union

import numpy as np

from .elements import Arc, LaneChange, Line
from .path import Path

__all__ = ["PathRanges", "random_path", "MIN_RANDOM_PATH_LENGTH", "HEADING_TOLERANCE"]

Interval = Tuple[float, float]

#: Default minimum length (m) of a random path: the longest ride without a reset is two episodes of
#: at most 1200 control steps (60 s) at up to 7 m/s = 840 m, plus margin for the preview (~11 m)
#: and for the rider drifting.
MIN_RANDOM_PATH_LENGTH = 1000.0
#: The start tangent of a random path lies within heading +- this angle (rad, paper: 5 deg).
HEADING_TOLERANCE = math.radians(5.0)

# Table 5 (curriculum parts 1..4): R, L_P and W_P in m.
_PARTS = {
    1: {"arc_radius": (14.0, 14.0), "lane_length": (20.0, 22.0), "lane_width": (2.0, 2.0)},
    2: {"arc_radius": (12.0, 14.0), "lane_length": (18.0, 22.0), "lane_width": (2.0, 4.0)},
    3: {"arc_radius": (10.0, 14.0), "lane_length": (16.0, 22.0), "lane_width": (2.0, 6.0)},
    4: {"arc_radius": (8.0, 14.0), "lane_length": (14.0, 22.0), "lane_width": (2.0, 8.0)},
}


def _interval(name: str, value, upper: float = math.inf) -> Interval:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an interval (a, b), got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if not 0.0 < a <= b <= upper:
        raise ValueError(f"{name} must satisfy 0 < a <= b{'' if upper == math.inf else f' <= {upper:.6g}'}, "
                         f"got {value!r}")
    return (a, b)


@dataclass(frozen=True)
class PathRanges:
    """Intervals a <= x <= b (drawn uniformly) of the random path elements.

    Table 4 (fixed): ``line_length`` L (m), ``arc_angle`` Phi (rad). Table 4 with Table 5's
    curriculum ranges: ``arc_radius`` |R| (m), ``lane_length`` L_P (m), ``lane_width`` |W_P| (m).
    The signs of R and W_P are drawn separately with probability 1/2 each.
    ``mix``: probabilities of (arc, lane change, line) elements (paper: 40 %, 40 %, 20 %).
    The defaults are curriculum part 4 (the widest).
    """

    line_length: Interval = (5.0, 15.0)
    arc_angle: Interval = (math.pi / 4.0, math.pi / 2.0)
    arc_radius: Interval = _PARTS[4]["arc_radius"]
    lane_length: Interval = _PARTS[4]["lane_length"]
    lane_width: Interval = _PARTS[4]["lane_width"]
    mix: Tuple[float, float, float] = (0.4, 0.4, 0.2)

    def __post_init__(self) -> None:
        for name in ("line_length", "arc_radius", "lane_length", "lane_width"):
            object.__setattr__(self, name, _interval(name, getattr(self, name)))
        object.__setattr__(self, "arc_angle", _interval("arc_angle", self.arc_angle, 2.0 * math.pi))
        try:
            mix = tuple(float(v) for v in self.mix)
        except (TypeError, ValueError):
            raise ValueError(f"mix must be three probabilities (arc, lane, line), got {self.mix!r}") from None
        if len(mix) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in mix) or abs(sum(mix) - 1.0) > 1e-9:
            raise ValueError(f"mix must be three probabilities >= 0 summing to 1 (arc, lane, line), got {self.mix!r}")
        if mix[1] + mix[2] <= 0.0:
            raise ValueError(f"mix must allow lane changes or lines (a path never starts with an arc), got {self.mix!r}")
        object.__setattr__(self, "mix", mix)

    @classmethod
    def for_part(cls, k: int) -> "PathRanges":
        """The ranges of curriculum part ``k`` = 1..4 (Table 4 + Table 5)."""
        if isinstance(k, bool) or k not in _PARTS:
            raise ValueError(f"curriculum part k must be one of 1, 2, 3, 4, got {k!r}")
        return cls(**_PARTS[int(k)])

    @classmethod
    def lerp(cls, a: "PathRanges", b: "PathRanges", frac: float) -> "PathRanges":
        """Ranges a + frac (b - a) with frac in [0, 1], every interval end (and ``mix``)
        interpolated linearly (the curriculum's widening from one part to the next)."""
        frac = float(frac)
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"frac must be in [0, 1], got {frac!r}")
        for name, r in (("a", a), ("b", b)):
            if not isinstance(r, PathRanges):
                raise ValueError(f"{name} must be a PathRanges, got {r!r}")
        kw = {}
        for f in fields(cls):
            x, y = getattr(a, f.name), getattr(b, f.name)
            kw[f.name] = tuple(xi + frac * (yi - xi) for xi, yi in zip(x, y))
        return cls(**kw)


def random_path(rng: Union[np.random.Generator, int, None] = None, part: int = 4,
                ranges: Optional[PathRanges] = None, start=(0.0, 0.0), heading: float = 0.0,
                min_length: float = MIN_RANDOM_PATH_LENGTH,
                heading_tolerance: float = HEADING_TOLERANCE) -> Path:
    """A random path by the paper's reset procedure.

    Elements are drawn one by one until the path is at least ``min_length`` m long: arcs, lane
    changes and lines with probabilities ``ranges.mix`` (40/40/20 %), never an arc first (then the
    first element is drawn again among lane changes and lines); geometric parameters uniform in
    ``ranges`` (default: ``PathRanges.for_part(part)``); signs of the arc radius and the lane-change
    width + or - with probability 1/2. The path starts at ``start`` (m) with its tangent at
    ``heading`` + U(-``heading_tolerance``, ``heading_tolerance``) (rad).
    ``rng``: a ``numpy.random.Generator`` or a seed; the same seed gives the same path.
    """
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    if ranges is None:
        ranges = PathRanges.for_part(part)
    elif not isinstance(ranges, PathRanges):
        raise ValueError(f"ranges must be a PathRanges or None, got {ranges!r}")
    min_length = float(min_length)
    if not (math.isfinite(min_length) and min_length > 0.0):
        raise ValueError(f"min_length must be finite and > 0 m, got {min_length!r}")
    heading = float(heading)
    heading_tolerance = float(heading_tolerance)
    if not math.isfinite(heading):
        raise ValueError(f"heading must be finite, got {heading!r}")
    if not (math.isfinite(heading_tolerance) and heading_tolerance >= 0.0):
        raise ValueError(f"heading_tolerance must be finite and >= 0 rad, got {heading_tolerance!r}")
    p_arc, p_lane, _ = ranges.mix
    start_heading = heading + rng.uniform(-heading_tolerance, heading_tolerance)
    elements = []
    total = 0.0
    while total < min_length:
        u = rng.random()
        if not elements and u < p_arc:
            # never start with an arc: redraw among lane changes and lines
            kind = "lane" if rng.random() * (1.0 - p_arc) < p_lane else "line"
        else:
            kind = "arc" if u < p_arc else ("lane" if u < p_arc + p_lane else "line")
        if kind == "arc":
            r = rng.uniform(*ranges.arc_radius)
            phi = rng.uniform(*ranges.arc_angle)
            e = Arc(-r if rng.random() < 0.5 else r, phi)
        elif kind == "lane":
            length = rng.uniform(*ranges.lane_length)
            w = rng.uniform(*ranges.lane_width)
            e = LaneChange(length, -w if rng.random() < 0.5 else w)
        else:
            e = Line(rng.uniform(*ranges.line_length))
        elements.append(e)
        total += e.arc_length
    return Path.from_elements(elements, start=start, heading=start_heading, closed=False)
