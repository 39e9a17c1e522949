"""WhippleBicycleEnv / make_env: specs, rollouts, seeding, termination, reset options, bad input."""
import dataclasses
import functools
import math

import numpy as np
import pytest
import torch
from torchrl.envs import ParallelEnv, SerialEnv
from torchrl.envs.utils import check_env_specs

from whipple_rl.bicycle import minimal_state
from whipple_rl.envs import (ETA_ROLL, ETA_Y, TRAINING_KEYS, ResetRanges, WhippleBicycleEnv, make_env,
                             make_parallel_env)
from whipple_rl.paths import Line, Path
from whipple_rl.settings import SETTINGS, feature_names


def straight(offset=0.0, heading=0.0, length=300.0, back=5.0):
    """A straight path through (0, offset) along ``heading``, starting ``back`` m behind."""
    c, s = math.cos(heading), math.sin(heading)
    return Path.from_elements([Line(length)], start=(-back * c, offset - back * s), heading=heading)


def step(env, td, action=0.0):
    td = td.set("action", torch.tensor([action], dtype=torch.float32))
    return env.step(td)["next"]


@pytest.mark.parametrize("name", list(SETTINGS))
def test_check_env_specs_all_settings(name):
    env = make_env(name, seed=1)
    check_env_specs(env)
    td = env.reset()
    assert td["observation"].shape == (len(feature_names(name)),)
    assert td["observation"].dtype == torch.float32
    assert env.action_spec.shape == (1,)
    assert env.action_spec.space.high.item() == pytest.approx(math.radians(70.0))


def test_observation_layout_prop_and_alt1():
    env = make_env("prop", seed=3)
    td = env.reset()
    q = td["q"]
    expected = torch.cat([q[:2], torch.cos(q[2:3]), torch.sin(q[2:3]), q[3:], td["t_P"]])
    torch.testing.assert_close(td["observation"], expected)
    env1 = make_env("alt1", seed=3)
    td1 = env1.reset()
    torch.testing.assert_close(td1["observation"], torch.cat([td1["q"], td1["t_P"]]))


def test_reset_randomisation_table4_and_path_at_P():
    env = make_env("prop", seed=5, ranges=ResetRanges.for_part(2))
    for _ in range(5):
        td = env.reset()
        q = td["q"].double().numpy()
        assert np.all(np.abs(q[:2]) <= 10.0) and abs(q[2]) <= math.pi + 1e-6
        assert abs(q[3]) <= 0.01 + 1e-6 and abs(q[4]) <= 0.01 + 1e-6
        assert abs(q[7]) <= 0.05 + 1e-6 and abs(q[8]) <= 0.01 + 1e-6
        assert 2.0 - 1e-4 <= td["speed"].item() <= 7.0 + 1e-4
        path = env.path
        np.testing.assert_allclose(path.position(0.0), q[:2], atol=1e-6)
        dyaw = (path.heading(0.0) - q[2] + math.pi) % (2 * math.pi) - math.pi
        assert abs(dyaw) <= math.radians(5.0) + 1e-6
        assert td["t0_rear"].item() < 1e-4 and td["path_s"].item() < 1e-4


def test_same_seed_same_rollout_and_different_seed_differs():
    actions = torch.linspace(-0.05, 0.05, 15)

    def ride(seed):
        env = make_env("prop", seed=seed)
        td = env.reset()
        obs = [td["observation"]]
        for a in actions:
            nxt = step(env, td, float(a))
            obs.append(nxt["observation"])
            td = nxt
        return torch.stack(obs)

    a, b, c = ride(7), ride(7), ride(8)
    assert torch.equal(a, b)
    assert not torch.allclose(a, c)


def test_serial_and_parallel_rollouts():
    serial = SerialEnv(2, functools.partial(make_env, "alt2"))
    serial.set_seed(0)
    r = serial.rollout(4)
    assert r["next", "observation"].shape == (2, 4, 16)
    serial.close()
    penv = ParallelEnv(2, functools.partial(make_env, "prop"), mp_start_method="fork")
    penv.set_seed(0)
    r = penv.rollout(4)
    assert r["next", "observation"].shape == (2, 4, 16)
    assert r["next", "reward"].shape == (2, 4, 1)
    penv.close()


@pytest.mark.parametrize("helper", [False, True])
def test_curriculum_ranges_reach_both_parallel_workers(helper):
    if helper:
        penv = make_parallel_env(2, "prop", seed=0, keys=TRAINING_KEYS + ("speed",))
    else:
        penv = ParallelEnv(2, functools.partial(make_env, "prop"), mp_start_method="fork")
        penv.set_seed(0)
    td = penv.reset()
    assert torch.allclose(td["speed"], torch.full((2, 1), 4.0), atol=1e-4)  # part 1: v = 4 m/s
    ranges = ResetRanges.for_part(4).replace(speed=(6.5, 6.5))
    penv.set_reset_ranges(ranges)
    got = penv.get_reset_ranges()
    assert got == [ranges, ranges]
    td = penv.reset()
    assert torch.allclose(td["speed"], torch.full((2, 1), 6.5), atol=1e-4)
    r = penv.rollout(3, break_when_any_done=False)
    assert r["next", "observation"].shape == (2, 3, 16) and r["next", "t0"].shape == (2, 3, 1)
    penv.close()


def test_training_keys_only():
    env = make_env("prop", seed=0, keys=TRAINING_KEYS)
    check_env_specs(env)
    td = env.rollout(2)
    assert set(td["next"].keys()) == set(TRAINING_KEYS) | {"reward", "done", "terminated", "truncated"}


def test_reset_options_reference_at_path_start_and_set_reset_options():
    path = straight(offset=1.0, heading=0.3)
    env = make_env("prop", seed=0, path=path, speed=5.0, initial_state="reference")
    td = env.reset()
    assert env.path is path
    q = td["q"].double().numpy()
    np.testing.assert_allclose(q[:2], path.position(0.0), atol=1e-5)
    assert q[2] == pytest.approx(0.3, abs=1e-6)
    np.testing.assert_allclose(q[3:9], 0.0, atol=1e-6)
    assert td["speed"].item() == pytest.approx(5.0, abs=1e-5)
    # change the options for the next resets
    q0 = minimal_state(speed=3.0, x_P=2.0, y_P=1.5, yaw=0.0, roll=0.02)
    env.set_reset_options(initial_state=q0, speed=None)
    td = env.reset()
    assert td["q"][0].item() == pytest.approx(2.0, abs=1e-5) and td["q"][3].item() == pytest.approx(0.02, abs=1e-6)
    assert td["speed"].item() == pytest.approx(3.0, abs=1e-5)
    lateral = -math.sin(0.3) * 2.0 + math.cos(0.3) * (1.5 - 1.0)  # distance of (2, 1.5) to the line
    assert td["t0_rear"].item() == pytest.approx(abs(lateral), abs=1e-5)
    env.set_reset_options(path=None, initial_state="random")
    env.reset()
    assert env.path is not path
    with pytest.raises(ValueError, match="initial_state"):
        env.set_reset_options(initial_state="upright")
    with pytest.raises(ValueError, match="max_episode_steps"):
        env.set_reset_options(max_episode_steps=-3)


def test_max_episode_steps_truncates():
    env = make_env("prop", path=straight(), speed=5.0, initial_state="reference", max_episode_steps=3)
    td = env.reset()
    flags = []
    for _ in range(3):
        td = step(env, td)
        flags.append((td["truncated"].item(), td["terminated"].item(), td["done"].item()))
    assert flags == [(False, False, False), (False, False, False), (True, False, True)]


def test_on_path_reward_one_and_distance_values():
    env = make_env("prop", path=straight(), speed=5.0, initial_state="reference")
    td = env.reset()
    for _ in range(3):
        td = step(env, td)
    assert td["reward"].item() == pytest.approx(1.0, abs=1e-3)
    assert td["t0"].item() == pytest.approx(td["t0_rear"].item())
    assert td["path_s"].item() == pytest.approx(3 * 0.05 * 5.0, abs=0.02)  # starts at s = 0


@pytest.mark.parametrize("offset,terminated", [(3.45, False), (3.55, True)])
def test_termination_at_distance(offset, terminated):
    q0 = minimal_state(speed=5.0)
    env = make_env("prop", path=straight(offset=offset), initial_state=q0)
    td = env.reset()
    assert td["t0_rear"].item() == pytest.approx(offset, abs=1e-5)
    nxt = step(env, td)
    assert nxt["terminated"].item() is terminated and nxt["done"].item() is terminated
    assert not nxt["truncated"].item() and not nxt["solver_failed"].item()
    assert nxt["reward"].item() == pytest.approx(max(0.0, (ETA_Y - nxt["t0_rear"].item()) / ETA_Y), abs=1e-6)


def test_termination_fires_when_roll_passes_45_deg():
    q0 = minimal_state(speed=4.0, roll=math.radians(42.0))  # falling over from 42 deg
    env = make_env("prop", path=straight(), initial_state=q0)
    td = env.reset()
    rolls, flags = [], []
    for _ in range(40):
        td = step(env, td)
        rolls.append(abs(td["q"][3].item()))
        flags.append(td["terminated"].item())
        if flags[-1]:
            break
    assert flags[-1], "the bicycle should have fallen past 45 deg"
    assert rolls[-1] > ETA_ROLL and all(r <= ETA_ROLL for r in rolls[:-1])
    assert not any(flags[:-1]) and len(flags) > 1
    assert not td["solver_failed"].item() and td["t0_rear"].item() < ETA_Y


def test_solver_failure_terminates_with_flag(monkeypatch):
    env = make_env("prop", path=straight(), speed=5.0, initial_state="reference")
    td = env.reset()
    sim = env.base_env.sim
    real = sim.step

    def failing(steer_set):
        res = real(steer_set)
        return dataclasses.replace(res, ok=False, q=np.full(10, np.nan), message="forced failure")

    monkeypatch.setattr(sim, "step", failing)
    nxt = step(env, td)
    assert nxt["solver_failed"].item() and nxt["terminated"].item() and nxt["done"].item()
    assert torch.isfinite(nxt["observation"]).all()  # the last valid state is shown
    torch.testing.assert_close(nxt["q"], td["q"])
    assert nxt["reward"].item() == pytest.approx(1.0, abs=1e-3)  # reward of the state shown
    td = env.reset()  # a reset recovers
    assert not td["solver_failed"].item()


def test_bad_actions_clip_nan_shape():
    env = make_env("prop", path=straight(), speed=5.0, initial_state="reference")
    td = env.reset()
    nxt = step(env, td, 2.0)  # > 70 deg
    assert nxt["action_clipped"].item() and nxt["clip_count"].item() == 1
    nxt = step(env, nxt, 0.1)
    assert not nxt["action_clipped"].item() and nxt["clip_count"].item() == 1
    nxt = step(env, nxt, -5.0)
    assert nxt["action_clipped"].item() and nxt["clip_count"].item() == 2
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite"):
            step(env, nxt, bad)
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(nxt.set("action", torch.zeros(2)))
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(nxt.set("action", torch.zeros(())))


def test_unknown_settings_and_bad_constructor_args():
    with pytest.raises(ValueError) as info:
        make_env("fast")
    assert all(name in str(info.value) for name in SETTINGS)
    with pytest.raises(ValueError, match="speed"):
        make_env("prop", speed=-1.0)
    with pytest.raises(ValueError, match="ranges"):
        WhippleBicycleEnv(ranges=(2, 7))


def test_random_path_grows_during_the_ride():
    env = make_env("prop", seed=2, speed=5.0)
    env.reset()
    base = env.base_env
    path = base.path
    base.ride.s = path.length - 5.0
    base._maybe_extend_path(5.0)
    new = base.path
    assert new.length > path.length + 50.0
    s = np.linspace(0.0, path.length, 50)
    np.testing.assert_allclose(new.position(s), path.position(s), atol=1e-9)


def test_base_env_key_subset():
    env = WhippleBicycleEnv(seed=0, keys=["q", "window_end"])
    check_env_specs(env)
    td = env.rollout(2)
    assert set(td["next"].keys()) == {"q", "window_end", "reward", "done", "terminated", "truncated"}
    with pytest.raises(ValueError, match="not keys"):
        WhippleBicycleEnv(keys=["q", "kappa"])


def test_wheel_angles_are_reported_modulo_two_pi():
    path = Path([Line(200.0)])
    wrapped = WhippleBicycleEnv(path=path, speed=6.0, initial_state="reference", seed=0)
    raw = WhippleBicycleEnv(path=path, speed=6.0, initial_state="reference", seed=0, wrap_wheel_angles=False)
    action = torch.zeros(1)
    # 40 steps = 2 s at 6 m/s: the wheels turn about 40 rad
    ra = raw.rollout(40, policy=lambda td: td.set("action", action.clone()), auto_reset=True)
    wa = wrapped.rollout(40, policy=lambda td: td.set("action", action.clone()), auto_reset=True)
    q_raw, q_wrapped = ra["next", "q"].numpy(), wa["next", "q"].numpy()
    assert q_raw[-1, 5] > 30 and q_raw[-1, 6] > 30                   # unwrapped: grows with the ride
    assert np.all(q_wrapped[:, 5:7] >= -math.pi) and np.all(q_wrapped[:, 5:7] < math.pi + 1e-6)
    diff = np.angle(np.exp(1j * (q_raw[:, 5:7].astype(float) - q_wrapped[:, 5:7])))
    assert np.abs(diff).max() < 1e-3                                  # the same angles
    np.testing.assert_allclose(np.delete(q_raw, [5, 6], axis=1), np.delete(q_wrapped, [5, 6], axis=1), atol=1e-6)
