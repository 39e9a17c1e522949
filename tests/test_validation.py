"""The validation rides (trainers.validation) on the stand-in env: scores, early stop, fallback."""
import pytest

from whipple_rl.trainers.agent import deterministic_actor
from whipple_rl.trainers.standin import make_standin_env
from whipple_rl.trainers.validation import better_fallback, ride_ranges, validation_errors


def test_validation_errors_scores_each_ride_and_stops_at_the_first_failure():
    env = make_standin_env(seed=0, max_steps=200, eta_y=1e9)
    actor = deterministic_actor(16, (8, 8))
    errors = validation_errors(env, actor, rides=3, ride_steps=30, distance_key="t0", eta_y=3.5, eta_e=0.2,
                               early_stop=False)
    assert len(errors) == 3 and all(0.0 <= e < 1.0 for e in errors)
    env.eta_y = 0.0       # every ride fails at its first step: e_i = 1
    assert validation_errors(env, actor, 3, 30, "t0", 3.5, 0.2, early_stop=False) == [1.0] * 3
    assert validation_errors(env, actor, 3, 30, "t0", 3.5, 0.2, early_stop=True) == [1.0]


def test_ride_ranges_spread_the_speeds_over_the_interval_ends_first():
    from whipple_rl.envs.ranges import ResetRanges

    part4 = ResetRanges.for_part(4)
    assert ride_ranges(part4, 3) == [part4] * 3                  # the paper's: every ride draws
    spread = ride_ranges(part4, 5, "spread")
    assert [r.speed for r in spread] == [(2.0, 2.0), (7.0, 7.0), (3.25, 3.25), (5.75, 5.75), (4.5, 4.5)]
    assert all(r.path == part4.path and r.roll == part4.roll for r in spread)   # only the speed is fixed
    assert sorted(r.speed[0] for r in ride_ranges(part4, 10, "spread")) == pytest.approx(
        [2 + 5 * i / 9 for i in range(10)])
    part1 = ResetRanges.for_part(1)                               # one speed: nothing to spread
    assert ride_ranges(part1, 4, "spread") == [part1] * 4
    with pytest.raises(ValueError, match="random.*spread"):
        ride_ranges(part4, 4, "even")


def test_validation_errors_sets_each_rides_ranges(monkeypatch):
    from whipple_rl.trainers.standin import StandinRanges

    env = make_standin_env(seed=0, max_steps=200, eta_y=1e9)
    seen = []
    set_ranges = env.set_reset_ranges
    monkeypatch.setattr(env, "set_reset_ranges", lambda r: (seen.append(r), set_ranges(r)))
    per_ride = ride_ranges(StandinRanges.for_part(2), 3, "spread")
    errors = validation_errors(env, deterministic_actor(16, (8, 8)), 3, 20, "t0", 3.5, 0.2, early_stop=False,
                               ranges=per_ride)
    assert len(errors) == 3 and seen == per_ride and [r.speed[0] for r in seen] == [2.0, 7.0, 4.5]
    with pytest.raises(ValueError, match="2 reset ranges for 3 rides"):
        validation_errors(env, deterministic_actor(16, (8, 8)), 3, 20, "t0", 3.5, 0.2, ranges=per_ride[:2])


@pytest.mark.parametrize("part, error, expected", [(1, 0.3, False), (3, 0.5, True), (2, 0.09, True), (2, 0.11, False)])
def test_better_fallback_prefers_harder_ranges_then_lower_error(part, error, expected):
    best = {"validation_part": 2, "validation_error": 0.1}
    assert better_fallback(part, error, best) is expected
    assert better_fallback(part, error, None) is True


def test_validation_helper_rides_as_one_process_would():
    """The helper's rides are those of an env of the same factory and seed in this process; a failed
    ride on one side stops the other (shared event); a failing job is reported; close() stops it."""
    from whipple_rl.trainers.standin import StandinRanges
    from whipple_rl.trainers.validation import ValidationHelper

    actor = deterministic_actor(16, (8, 8))
    ranges = StandinRanges.for_part(2)
    helper = ValidationHelper(make_standin_env, "prop", 123, {"max_steps": 200, "eta_y": 1e9}, 16, (8, 8))
    try:
        helper.start(actor.net.state_dict(), ranges, 3, 30, "t0", 3.5, 0.2, early_stop=False)
        got = helper.result()
        here = make_standin_env(seed=123, max_steps=200, eta_y=1e9)
        here.set_reset_ranges(ranges)
        assert got == validation_errors(here, actor, 3, 30, "t0", 3.5, 0.2, early_stop=False)
        assert len(got) == 3 and all(0.0 <= e <= 1.0 for e in got) and len(set(got)) > 1
        # a failure here (the shared event set) stops the helper's rides: of a long job it rides few
        helper.start(actor.net.state_dict(), ranges, 2000, 200, "t0", 3.5, 0.2, early_stop=True)
        helper.stop_event.set()
        assert len(helper.result()) < 2000
        with pytest.raises(RuntimeError, match="result"):
            helper.start(actor.net.state_dict(), ranges, 1, 30, "t0", 3.5, 0.2, True)
            helper.start(actor.net.state_dict(), ranges, 1, 30, "t0", 3.5, 0.2, True)
        helper.result()
        # a job that fails in the helper (no reset ranges: the reset raises) is an error here, and
        # the helper takes the next job
        helper.start(actor.net.state_dict(), None, 1, 30, "t0", 3.5, 0.2, True)
        with pytest.raises(RuntimeError, match="validation helper failed: AttributeError"):
            helper.result()
        helper.start(actor.net.state_dict(), ranges, 1, 30, "t0", 3.5, 0.2, True)
        assert len(helper.result()) == 1
        # validate(): half the rides here (on this env, its ranges set), the rest in the helper
        mine = make_standin_env(seed=7, max_steps=200, eta_y=1e9)
        got = helper.validate(mine, actor, ranges, 5, 30, "t0", 3.5, 0.2, early_stop=False)
        twin = make_standin_env(seed=7, max_steps=200, eta_y=1e9)
        twin.set_reset_ranges(ranges)
        assert len(got) == 5 and mine.reset_count == 3 and mine.get_reset_ranges() == ranges
        assert got[:3] == validation_errors(twin, actor, 3, 30, "t0", 3.5, 0.2, early_stop=False)
        # per-ride ranges: the even-numbered rides here, the odd-numbered ones in the helper
        per_ride = ride_ranges(ranges, 4, "spread")
        got = helper.validate(mine, actor, per_ride, 4, 30, "t0", 3.5, 0.2, early_stop=False)
        assert len(got) == 4 and mine.reset_count == 5 and mine.get_reset_ranges() == per_ride[2]
    finally:
        helper.close()
    assert not helper.is_alive()


@pytest.mark.parametrize("flag, expected", [([], True), (["--recipe", "paper"], False),
                                            (["--recipe", "paper", "--validation-helper", "on"], True),
                                            (["--validation-helper", "off"], False)])
def test_train_cli_validation_helper_flag(tmp_path, flag, expected):
    import argparse

    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = config_from_args(parser.parse_args(["--total-steps", "10", "--out", str(tmp_path)] + flag))
    assert cfg.val_helper is expected
    assert ("--validation-helper on" in cfg.command) is expected


def test_train_cli_validation_speeds_flag(tmp_path):
    import argparse

    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    base = ["--total-steps", "10", "--out", str(tmp_path)]
    assert config_from_args(parser.parse_args(base)).val_speeds == "random"
    cfg = config_from_args(parser.parse_args(base + ["--validation-speeds", "spread"]))
    assert cfg.val_speeds == "spread" and "--validation-speeds spread" in cfg.command
