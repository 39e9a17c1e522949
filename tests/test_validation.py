"""The validation rides (trainers.validation) on the stand-in env: scores, early stop, fallback."""
import pytest

from whipple_rl.trainers.agent import deterministic_actor
from whipple_rl.trainers.standin import make_standin_env
from whipple_rl.trainers.validation import better_fallback, validation_errors


def test_validation_errors_scores_each_ride_and_stops_at_the_first_failure():
    env = make_standin_env(seed=0, max_steps=200, eta_y=1e9)
    actor = deterministic_actor(16, (8, 8))
    errors = validation_errors(env, actor, rides=3, ride_steps=30, distance_key="t0", eta_y=3.5, eta_e=0.2,
                               early_stop=False)
    assert len(errors) == 3 and all(0.0 <= e < 1.0 for e in errors)
    env.eta_y = 0.0       # every ride fails at its first step: e_i = 1
    assert validation_errors(env, actor, 3, 30, "t0", 3.5, 0.2, early_stop=False) == [1.0] * 3
    assert validation_errors(env, actor, 3, 30, "t0", 3.5, 0.2, early_stop=True) == [1.0]


@pytest.mark.parametrize("part, error, expected", [(1, 0.3, False), (3, 0.5, True), (2, 0.09, True), (2, 0.11, False)])
def test_better_fallback_prefers_harder_ranges_then_lower_error(part, error, expected):
    best = {"validation_part": 2, "validation_error": 0.1}
    assert better_fallback(part, error, best) is expected
    assert better_fallback(part, error, None) is True
