"""Reset (initialisation) ranges of the environment: paper Table 4, curriculum parts of Table 5."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Tuple

if TYPE_CHECKING:  # pragma: no cover
    from ..paths import PathRanges

Interval = Tuple[float, float]

#: Table 5, forward velocity v (m/s) per curriculum part 1..4.
SPEED_PARTS: dict[int, Interval] = {1: (4.0, 4.0), 2: (2.0, 7.0), 3: (2.0, 7.0), 4: (2.0, 7.0)}


def _path_ranges_part(k: int):
    from ..paths import PathRanges

    return PathRanges.for_part(k)


def _check_interval(name: str, value) -> Interval:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an interval (a, b), got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a > b:
        raise ValueError(f"{name} must be a finite interval with a <= b, got {value!r}")
    return (a, b)


@dataclass(frozen=True)
class ResetRanges:
    """Intervals a <= x <= b the reset draws from (uniformly), SI units.

    speed: forward velocity v, m/s (curriculum, Table 5). path: ``whipple_rl.paths.PathRanges``
    (element geometry, Table 4 lower part and Table 5). The remaining fields are Table 4's upper part
    (not changed by the curriculum): position = x_P and y_P in m, yaw / roll / steer / wheel_angle in rad,
    roll_rate / steer_rate in rad/s; path_heading_offset: the path's start tangent lies within
    yaw +- this angle (rad, 5 deg).
    """

    speed: Interval = SPEED_PARTS[1]
    path: "PathRanges" = field(default_factory=lambda: _path_ranges_part(1))
    position: Interval = (-10.0, 10.0)
    yaw: Interval = (-math.pi, math.pi)
    roll: Interval = (-0.01, 0.01)
    steer: Interval = (-0.01, 0.01)
    wheel_angle: Interval = (-math.pi, math.pi)
    roll_rate: Interval = (-0.05, 0.05)
    steer_rate: Interval = (-0.01, 0.01)
    path_heading_offset: float = math.radians(5.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ("path", "path_heading_offset"):
                continue
            object.__setattr__(self, f.name, _check_interval(f.name, getattr(self, f.name)))
        if self.speed[0] <= 0:
            raise ValueError(f"speed must be > 0 m/s, got {self.speed!r}")
        if not (math.isfinite(self.path_heading_offset) and self.path_heading_offset >= 0):
            raise ValueError(f"path_heading_offset must be >= 0 rad, got {self.path_heading_offset!r}")

    @classmethod
    def for_part(cls, k: int) -> "ResetRanges":
        """The ranges of curriculum part k = 1..4 (Tables 4 and 5)."""
        if k not in SPEED_PARTS:
            raise ValueError(f"curriculum part k must be one of 1, 2, 3, 4, got {k!r}")
        return cls(speed=SPEED_PARTS[k], path=_path_ranges_part(k))

    @classmethod
    def lerp(cls, a: "ResetRanges", b: "ResetRanges", frac: float) -> "ResetRanges":
        """Ranges a + frac (b - a), frac in [0, 1], interval ends interpolated one by one (used to
        widen the ranges linearly from one curriculum part to the next)."""
        frac = float(frac)
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"frac must be in [0, 1], got {frac!r}")
        from ..paths import PathRanges

        def mix(x, y):
            return tuple(xi + frac * (yi - xi) for xi, yi in zip(x, y))

        kwargs = {f.name: mix(getattr(a, f.name), getattr(b, f.name)) for f in fields(cls)
                  if f.name not in ("path", "path_heading_offset")}
        return cls(path=PathRanges.lerp(a.path, b.path, frac),
                   path_heading_offset=a.path_heading_offset + frac * (b.path_heading_offset - a.path_heading_offset),
                   **kwargs)

    def replace(self, **changes) -> "ResetRanges":
        """A copy with some fields changed."""
        return replace(self, **changes)
