"""The paper's episode windows (n_max, n_min) and the two-window truncation rule (section 4).

Short windows (n_max = 12, n_min = 8) on a straight path at a self-stable 5 m/s keep this fast; a
failure is forced by shrinking eta_y for one step (the bicycle stays close to, not on, the path).
"""
import pytest
import torch

from whipple_rl.envs import make_env
from whipple_rl.paths import Line, Path

N_MAX, N_MIN = 12, 8
KEYS = ("ride_step", "window_step", "window_end", "window_full", "full_windows", "terminated", "truncated")


@pytest.fixture
def env():
    path = Path.from_elements([Line(400.0)], start=(-5.0, 0.0), heading=0.0)
    return make_env("prop", path=path, speed=5.0, initial_state="reference", n_max=N_MAX, n_min=N_MIN)


def run(env, td, n, fail_at=None):
    """n steps (or until done); the step number fail_at (1-based) is forced to fail. Returns rows."""
    rows = []
    for i in range(1, n + 1):
        base = env.base_env
        eta_roll = base.eta_roll
        if i == fail_at:
            base.eta_roll = -1.0  # |roll| > -1: a failure at this step
        td = env.step(td.set("action", torch.zeros(1)))["next"]
        base.eta_roll = eta_roll
        rows.append({k: td[k].item() for k in KEYS})
        if td["done"].item():
            break
    return td, rows


def test_ride_without_failure_truncated_after_two_full_windows(env):
    td = env.reset()
    assert td["window_step"].item() == 0 and td["ride_step"].item() == 0
    td, rows = run(env, td, 100)
    assert len(rows) == 2 * N_MAX and rows[-1]["truncated"] and not rows[-1]["terminated"]
    ends = [r["ride_step"] for r in rows if r["window_end"]]
    assert ends == [N_MAX, 2 * N_MAX]
    assert all(r["window_full"] == r["window_end"] for r in rows)
    assert [r["full_windows"] for r in rows if r["window_end"]] == [1, 2]
    assert [r["window_step"] for r in rows[:3]] == [1, 2, 3] and rows[N_MAX]["window_step"] == 1
    td = env.reset()  # the clock starts a new window, the ride counters restart
    assert td["window_step"].item() == 0 and td["full_windows"].item() == 0 and td["ride_step"].item() == 0


def test_early_failure_keeps_the_window_open_and_next_ride_needs_two_whole_windows(env):
    td = env.reset()
    td, rows = run(env, td, 100, fail_at=4)
    assert len(rows) == 4 and rows[-1]["terminated"] and not rows[-1]["window_end"]  # 4 < n_min
    td = env.reset()
    assert td["window_step"].item() == 4  # the window clock runs on across the reset
    td, rows = run(env, td, 100)
    # the window ends after 8 more steps, but this ride did not cover all of it
    first_end = next(r for r in rows if r["window_end"])
    assert first_end["ride_step"] == N_MAX - 4 and first_end["window_full"] and first_end["full_windows"] == 0
    assert rows[-1]["truncated"] and rows[-1]["ride_step"] == (N_MAX - 4) + 2 * N_MAX
    assert rows[-1]["full_windows"] == 2


def test_late_failure_ends_the_window(env):
    td = env.reset()
    td, rows = run(env, td, 100, fail_at=N_MIN + 1)
    last = rows[-1]
    assert last["terminated"] and last["window_end"] and not last["window_full"]
    assert last["window_step"] == N_MIN + 1
    td = env.reset()
    assert td["window_step"].item() == 0  # a new window starts with the new ride


def test_failure_exactly_at_n_min_ends_the_window(env):
    td = env.reset()
    td, rows = run(env, td, 100, fail_at=N_MIN)
    assert rows[-1]["terminated"] and rows[-1]["window_end"] and rows[-1]["window_step"] == N_MIN


def test_reset_windows_and_counters_property(env):
    td = env.reset()
    td, rows = run(env, td, 5)
    assert env.base_env.counters["window_step"] == 5
    env.reset_windows()
    td = env.reset()
    assert td["window_step"].item() == 0


def test_default_window_lengths_are_the_papers():
    e = make_env("prop")
    assert (e.base_env.n_max, e.base_env.n_min) == (1200, 800)
