"""Curriculum logic with a fake validator, validation schedule, validation error arithmetic."""
import math

import numpy as np
import pytest

from whipple_rl.trainers.curriculum import (ETA_E, ETA_Y, Curriculum, CurriculumState, ValidationSchedule,
                                            ride_error, validation_success)
from whipple_rl.trainers.standin import StandinRanges


def make_curriculum(n_dec=1000):
    return Curriculum(n_dec, StandinRanges.for_part, StandinRanges.lerp)


# -- validation error arithmetic ---------------------------------------------------------------------
def test_ride_error_failure_is_one():
    assert ride_error([0.0] * 10, failed=True) == 1.0


def test_ride_error_mean_over_last_80_percent():
    # 600 steps: first 120 (20 %) ignored
    d = np.concatenate([np.full(120, 3.0), np.full(480, 0.35)])
    assert ride_error(d, failed=False) == pytest.approx(0.35 / 3.5)
    d2 = np.linspace(0.0, 1.0, 600)
    assert ride_error(d2, failed=False) == pytest.approx(np.mean(d2[120:]) / ETA_Y)


def test_ride_error_uses_absolute_distance_and_clips():
    assert ride_error([-0.7] * 10, failed=False) == pytest.approx(0.2)
    assert ride_error([10.0] * 10, failed=False) == 1.0
    assert ride_error([0.1, float("nan")], failed=False) == 1.0
    with pytest.raises(ValueError, match="distances"):
        ride_error([], failed=False)


def test_success_threshold():
    assert ETA_E == pytest.approx(0.2 / 3.5)
    assert validation_success([ETA_E] * 10)
    assert not validation_success([0.0] * 9 + [ETA_E + 1e-6])
    # a ride at exactly 0.2 m mean distance succeeds, at 0.21 m it fails
    assert validation_success([ride_error([0.2] * 600, False)])
    assert not validation_success([ride_error([0.21] * 600, False)])
    with pytest.raises(ValueError):
        validation_success([])


# -- curriculum with a fake validator ---------------------------------------------------------------
def drive(curriculum, schedule, outcomes, step=100, total=30_000):
    """Fake training loop: no failures ever; the fake validator returns the scripted outcomes."""
    log, s, it = [], 0, iter(outcomes)
    while s < total:
        s += step
        schedule.observe(np.zeros((schedule.n_workers, step // schedule.n_workers), dtype=bool))
        widening = curriculum.widening(s)
        if schedule.due(s, widening):
            assert not widening
            try:
                ok = next(it)
            except StopIteration:
                break
            event = curriculum.on_validation(s, ok)
            schedule.validated(s)
            log.append((s, curriculum.part, event))
    return log


def test_curriculum_advances_widens_and_ends():
    cur, sch = make_curriculum(n_dec=1000), ValidationSchedule(2, n_max=200, min_gap=400)
    log = drive(cur, sch, [False, True, True, False, True, True, True])
    events = [e for _, _, e in log]
    assert events == ["none", "advance", "advance", "none", "advance", "end", "none"]
    parts = [p for _, p, _ in log]
    assert parts == [1, 2, 3, 3, 4, 4, 4]
    # after an advance the next validation waits until widening (n_dec = 1000 steps) is over
    for (s0, _, e0), (s1, _, _) in zip(log, log[1:]):
        if e0 == "advance":
            assert s1 - s0 >= 1000
        else:
            assert s1 - s0 >= 400
    assert cur.complete and cur.state.steps_to_end == log[5][0]
    assert [a[1] for a in cur.state.advances] == [2, 3, 4]


def test_widening_is_linear_between_parts():
    cur = make_curriculum(n_dec=1000)
    cur.state = CurriculumState()
    assert cur.ranges(0) == StandinRanges.for_part(1)
    assert cur.on_validation(5000, True) == "advance"
    assert cur.widening(5000) and cur.widening(5999) and not cur.widening(6000)
    a, b = StandinRanges.for_part(1), StandinRanges.for_part(2)
    mid = cur.ranges(5500)
    assert mid.speed[0] == pytest.approx(a.speed[0] + 0.5 * (b.speed[0] - a.speed[0]))
    assert mid.offset == pytest.approx(a.offset + 0.5 * (b.offset - a.offset))
    assert cur.ranges(6000) == b
    with pytest.raises(RuntimeError, match="widening"):
        cur.on_validation(5500, True)


def test_curriculum_state_round_trip():
    cur = make_curriculum()
    cur.on_validation(100, True)
    cur2 = make_curriculum()
    cur2.load_state_dict(cur.state_dict())
    assert cur2.state == cur.state and cur2.ranges(600) == cur.ranges(600)


def test_n_dec_validation():
    with pytest.raises(ValueError, match="n_dec"):
        Curriculum(-1, StandinRanges.for_part, StandinRanges.lerp)


# -- schedule ------------------------------------------------------------------------------------
def test_schedule_needs_failure_free_window():
    sch = ValidationSchedule(2, n_max=100, min_gap=50)
    f = np.zeros((2, 60), dtype=bool)
    f[0, 30] = f[1, 10] = True
    sch.observe(f)
    assert not sch.due(60, False)           # clean runs: 29 / 49 steps
    f = np.zeros((2, 60), dtype=bool)
    f[0, 5] = True
    sch.observe(f)                          # worker 1: 49 + 60 = 109 clean steps
    assert sch.window_seen and sch.due(120, False)
    assert not sch.due(120, True)           # never while widening
    sch.validated(120)
    assert not sch.due(400, False)          # a new window is needed
    sch.observe(np.zeros((2, 100), dtype=bool))
    assert not sch.due(160, False)          # min_gap after the last validation
    assert sch.due(170, False)


def test_schedule_window_inside_one_batch():
    sch = ValidationSchedule(1, n_max=100, min_gap=0)
    f = np.zeros((1, 300), dtype=bool)
    f[0, [10, 150]] = True                  # clean run of 139 steps between the failures
    sch.observe(f)
    assert sch.window_seen
    sch2 = ValidationSchedule(1, n_max=100, min_gap=0)
    f = np.zeros((1, 300), dtype=bool)
    f[0, ::90] = True
    sch2.observe(f)
    assert not sch2.window_seen


def test_shared_curriculum_reaches_env_through_pickle(tmp_path):
    """The ranges published by the main process reach a (pickled) worker env at its next reset."""
    import pickle

    from torchrl.envs import TransformedEnv

    from whipple_rl.trainers.standin import StandinEnv
    from whipple_rl.trainers.sync import CurriculumSync, SharedCurriculum

    shared = SharedCurriculum(tmp_path / "cur.shm", create=True)
    worker_copy = pickle.loads(pickle.dumps(shared))
    env = TransformedEnv(StandinEnv(seed=0), CurriculumSync(worker_copy, StandinRanges.for_part, StandinRanges.lerp))
    env.reset()
    assert env.base_env.ranges == StandinRanges.for_part(1)
    shared.publish(1, 2, 0.5)
    assert env.base_env.ranges == StandinRanges.for_part(1)   # only at the next reset
    env.reset()
    assert env.base_env.ranges == StandinRanges.lerp(StandinRanges.for_part(1), StandinRanges.for_part(2), 0.5)
    shared.publish(3, 3, 1.0)
    env.reset()
    assert env.base_env.ranges == StandinRanges.for_part(3)
