"""ResetRanges: Table 4 defaults, Table 5 curriculum parts, lerp, bad input."""
import math

import pytest

from whipple_rl.envs import ResetRanges
from whipple_rl.paths import PathRanges


def test_parts_table5():
    speeds = {k: ResetRanges.for_part(k).speed for k in (1, 2, 3, 4)}
    assert speeds == {1: (4.0, 4.0), 2: (2.0, 7.0), 3: (2.0, 7.0), 4: (2.0, 7.0)}
    for k in (1, 2, 3, 4):
        assert ResetRanges.for_part(k).path == PathRanges.for_part(k)
    r = ResetRanges()
    assert r == ResetRanges.for_part(1)
    assert r.position == (-10.0, 10.0) and r.yaw == (-math.pi, math.pi)
    assert r.roll == r.steer == r.steer_rate == (-0.01, 0.01) and r.roll_rate == (-0.05, 0.05)
    assert r.wheel_angle == (-math.pi, math.pi) and r.path_heading_offset == pytest.approx(math.radians(5))


def test_lerp_between_parts():
    a, b = ResetRanges.for_part(1), ResetRanges.for_part(2)
    mid = ResetRanges.lerp(a, b, 0.5)
    assert mid.speed == (3.0, 5.5)
    assert mid.path == PathRanges.lerp(a.path, b.path, 0.5)
    assert ResetRanges.lerp(a, b, 0.0) == a and ResetRanges.lerp(a, b, 1.0) == b
    with pytest.raises(ValueError, match="frac"):
        ResetRanges.lerp(a, b, 1.5)


@pytest.mark.parametrize("kwargs", [dict(speed=(5.0, 4.0)), dict(speed=(-1.0, 2.0)), dict(roll=(0.0,)),
                                    dict(yaw=(0.0, float("nan")))])
def test_bad_ranges(kwargs):
    with pytest.raises(ValueError):
        ResetRanges(**kwargs)
    with pytest.raises(ValueError, match="part"):
        ResetRanges.for_part(5)


def test_speed_sampling_arcsine_draws_more_rides_near_both_ends():
    """speed_sampling="arcsine": speeds a + (b - a) Beta(1/2, 1/2), inside [a, b], about a fifth in each
    outer tenth (uniform: a tenth); a fixed speed stays fixed; an unknown choice is a ValueError."""
    import numpy as np

    from whipple_rl.envs import WhippleBicycleEnv
    from whipple_rl.paths import Line, Path

    line = Path.from_elements([Line(50.0)])   # a fixed path: the resets draw no random paths
    fractions = {}
    for sampling in ("uniform", "arcsine"):
        env = WhippleBicycleEnv(ranges=ResetRanges.for_part(4), path=line, speed_sampling=sampling, seed=3)
        v = np.array([float(env.reset()["speed"]) for _ in range(150)])
        assert v.min() >= 2.0 - 1e-4 and v.max() <= 7.0 + 1e-4
        fractions[sampling] = float(np.mean((v < 2.5) | (v > 6.5)))
    assert fractions["arcsine"] > 0.28 and fractions["uniform"] < 0.28
    fixed = WhippleBicycleEnv(ranges=ResetRanges.for_part(4), path=line, speed=3.0, speed_sampling="arcsine")
    assert float(fixed.reset()["speed"]) == pytest.approx(3.0, abs=1e-3)
    with pytest.raises(ValueError, match="speed_sampling"):
        WhippleBicycleEnv(speed_sampling="ends")
