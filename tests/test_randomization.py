"""Training for robustness: the env's set_bicycle, the SensorNoise transform, DomainRandomization
draws, the worker env that applies them, and ``whipple-rl train --randomize``."""
import dataclasses
import json
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv

from whipple_rl.bicycle import BicycleParameters, SteeringDrive
from whipple_rl.envs.env import WhippleBicycleEnv
from whipple_rl.policy_file import read_policy_metadata
from whipple_rl.scenarios import BicycleChange, DriveChange, LateralPushes, Push, heavier_rider
from whipple_rl.trainers.collection import default_env_factory, worker_env
from whipple_rl.trainers.randomization import (PRESETS, DomainRandomization, RandomizeRides,
                                               randomization_from_spec)
from whipple_rl.trainers.standin import StandinEnv
from whipple_rl.transforms import SensorNoise


def _ride(env, steps=30):
    """q (steps, 10) of an open-loop steering ride from the reference state at 4 m/s."""
    td = env.reset()
    qs = []
    for k in range(steps):
        td.set("action", torch.tensor([0.05 * math.sin(0.3 * k)]))
        td = env.step(td)["next"]
        qs.append(td["q"].numpy().copy())
    return np.array(qs)


@pytest.fixture(scope="module")
def env():
    return WhippleBicycleEnv(speed=4.0, initial_state="reference", max_episode_steps=math.inf, seed=0,
                             keys=("q",))


def test_set_bicycle_rides_another_bicycle_and_back(env):
    nominal = _ride(env)
    assert np.array_equal(_ride(env), nominal)        # the same open-loop ride replays exactly
    env.set_bicycle(params=heavier_rider(1.5).apply(BicycleParameters()))
    heavy = _ride(env)                                 # takes effect at this ride's reset
    assert env.params.m_B == pytest.approx(1.5 * BicycleParameters().m_B)
    assert np.abs(heavy[:, 3] - nominal[:, 3]).max() > 1e-3   # roll differs
    env.set_bicycle(drive=SteeringDrive(P=3.0, D=0.5))
    weak = _ride(env)
    assert env.params == BicycleParameters() and env.config.drive.P == 3.0
    assert np.abs(weak[:, 4] - nominal[:, 4]).max() > 1e-3    # steer follows the set angle worse
    env.set_bicycle()                                  # back to the bicycle the env was made with
    assert np.array_equal(_ride(env), nominal)
    assert env.params == BicycleParameters() and env.config.drive == SteeringDrive()


def test_set_bicycle_pushes(env):
    nominal = _ride(env)
    env.set_bicycle(pushes=LateralPushes((Push(time=0.5, force=300.0, duration=0.2),)))
    pushed = _ride(env)
    assert np.array_equal(pushed[:10], nominal[:10])   # before the push (0.5 s = 10 control steps)
    assert np.abs(pushed[12:, 3] - nominal[12:, 3]).max() > 1e-3
    env.set_bicycle()
    assert np.array_equal(_ride(env), nominal)


def test_set_bicycle_bad_input(env):
    with pytest.raises(ValueError, match="BicycleParameters and a SteeringDrive"):
        env.set_bicycle(params={"m_B": 90.0})
    with pytest.raises(ValueError, match="force_at"):
        env.set_bicycle(pushes=[Push(time=1.0, force=10.0)])


def test_sensor_noise_statistics_seed_and_spec():
    std = [0.05, 0.0, 0.02]
    noise = SensorNoise(std, scale=2.0, seed=3)
    n = 20_000
    out = noise(TensorDict({"observation": torch.ones(n, 3)}, batch_size=[n]))["observation"] - 1.0
    assert out.mean(0).abs().max() < 4 * 0.1 / math.sqrt(n)
    assert torch.allclose(out.std(0), 2.0 * torch.tensor(std), rtol=0.03)
    again = SensorNoise(std, scale=2.0, seed=3)(TensorDict({"observation": torch.ones(n, 3)}, batch_size=[n]))
    assert torch.equal(again["observation"] - 1.0, out)
    # on an env: the spec is kept, every step and reset is noised, a wrong length is an error
    base = StandinEnv(n_obs=4, seed=0)
    env = TransformedEnv(base, SensorNoise([0.1] * 4, seed=0))
    assert env.observation_spec["observation"] == base.observation_spec["observation"]
    td = env.rollout(5)
    clean = TransformedEnv(StandinEnv(n_obs=4, seed=0), SensorNoise([0.0] * 4, seed=0)).rollout(5)
    assert not torch.allclose(td["observation"], clean["observation"])
    with pytest.raises(ValueError, match="4 features, std has 2"):
        TransformedEnv(StandinEnv(n_obs=4), SensorNoise([0.1, 0.1])).observation_spec
    with pytest.raises(ValueError, match="finite numbers >= 0"):
        SensorNoise([0.1, -1.0])


def test_draws_are_reproducible_and_within_the_ranges():
    r = PRESETS["default"]
    a = [r.draw(np.random.default_rng(7)) for _ in range(2)]
    assert a[0] == a[1]
    assert r.draw(np.random.default_rng(8)) != a[0]
    rng = np.random.default_rng(0)
    draws = [r.draw(rng) for _ in range(200)]
    mass = [dict(d.bicycle.factors)["m_B"] for d in draws]
    assert r.mass_factor[0] <= min(mass) < max(mass) <= r.mass_factor[1]
    trail = [dict(d.bicycle.factors)["trail"] for d in draws]
    assert r.trail_factor[0] <= min(trail) < max(trail) <= r.trail_factor[1]
    assert all(r.p_factor[0] <= d.drive.p_factor <= r.p_factor[1] for d in draws)
    assert all(r.noise_scale[0] <= d.noise_scale <= r.noise_scale[1] for d in draws)
    pushes = [p for d in draws for p in d.pushes.pushes]
    assert pushes and all(abs(p.force) * p.duration <= r.push_impulse[1] + 1e-9 for p in pushes)
    assert {p.force > 0 for p in pushes} == {True, False}
    # about push_rate pushes per second over the horizon
    assert len(pushes) / len(draws) == pytest.approx(r.push_rate * 120.0, rel=0.2)
    assert DomainRandomization().draw(rng).pushes.pushes == ()


def test_bicycle_drive_preset_is_defaults_bicycle_and_drive_without_noise_or_pushes():
    full, part = PRESETS["default"], PRESETS["bicycle-drive"]
    for name in ("mass_factor", "trail_factor", "p_factor", "d_factor"):
        assert getattr(part, name) == getattr(full, name)
    assert part.changes_bicycle() and randomization_from_spec("bicycle-drive") == part
    draws = [part.draw(np.random.default_rng(s)) for s in range(20)]
    assert all(d.noise_scale == 0.0 and d.pushes.pushes == () for d in draws)
    assert len({d.drive.p_factor for d in draws}) == 20


def test_bad_randomization_input(tmp_path):
    with pytest.raises(ValueError, match="mass_factor"):
        DomainRandomization(mass_factor=(-0.5, 1.2))
    with pytest.raises(ValueError, match="p_factor"):
        DomainRandomization(p_factor=(1.5, 0.5))
    with pytest.raises(ValueError, match="trail"):   # a trail factor that puts the contact beyond the wheelbase
        DomainRandomization(trail_factor=(1.0, 20.0))
    with pytest.raises(ValueError, match="none, default, bicycle-drive or an existing .json file"):
        randomization_from_spec("heavy")
    bad = tmp_path / "r.json"
    bad.write_text(json.dumps({"mass": [1, 2]}))
    with pytest.raises(ValueError, match="unknown field 'mass'; valid: mass_factor"):
        randomization_from_spec(str(bad))
    good = tmp_path / "g.json"
    good.write_text(json.dumps(PRESETS["default"].to_dict()))
    assert randomization_from_spec(str(good)) == PRESETS["default"]
    assert randomization_from_spec("none") is None
    with pytest.raises(ValueError, match="has no set_bicycle"):
        TransformedEnv(StandinEnv(), RandomizeRides(PRESETS["default"], seed=0)).reset()


def test_worker_env_draws_each_ride_reproducibly():
    r = PRESETS["default"]

    def bicycles(seed, resets=3):
        env = worker_env(default_env_factory, "prop", seed, {}, randomization=r)
        out = []
        draw, noise = (next(t for t in env.transform if isinstance(t, k)) for k in (RandomizeRides, SensorNoise))
        for _ in range(resets):
            env.reset()
            out.append((env.base_env.params, env.base_env.config.drive))
            assert noise.scale == draw.last_draw.noise_scale   # the ride's noise scale reaches the noise
        env.close()
        return out

    first = bicycles(11)
    assert first == bicycles(11)
    assert len({p.m_B for p, _ in first}) == 3
    nominal = BicycleParameters()
    for p, d in first:
        assert r.mass_factor[0] <= p.m_B / nominal.m_B <= r.mass_factor[1]
        assert r.d_factor[0] <= d.D / SteeringDrive().D <= r.d_factor[1]
    assert bicycles(12, 1) != first[:1]


def test_cli_train_records_the_randomization(tmp_path, capsys):
    """A stand-in run (the stand-in has no bicycle: noise only) records it in summary.json and the policy."""
    from whipple_rl.cli import main

    spec = tmp_path / "noise.json"
    spec.write_text(json.dumps({"noise_scale": [0.5, 2.0]}))
    out = tmp_path / "run"
    assert main(["train", "--standin-env", "--total-steps", "300", "--out", str(out), "--workers", "1",
                 "--no-progress", "--randomize", str(spec)]) == 0
    s = json.loads((out / "summary.json").read_text())
    expected = dataclasses.replace(DomainRandomization(), noise_scale=(0.5, 2.0)).to_dict()
    assert s["randomization"] == expected
    assert f"--randomize {spec}" in s["command"]
    assert read_policy_metadata(out / "policy.pt")["randomization"] == expected
    resume = ["train", "--standin-env", "--total-steps", "300", "--out", str(out), "--workers", "1",
              "--no-progress", "--resume"]
    assert main(resume) == 2                                  # not the run's randomization
    assert "resume with the same --randomize" in capsys.readouterr().err
    assert main(["train", "--standin-env", "--total-steps", "10", "--out", str(tmp_path / "x"),
                 "--randomize", "heavy"]) == 2
    assert main(["train", "--standin-env", "--total-steps", "10", "--out", str(tmp_path / "y"),
                 "--randomize", "default"]) == 2              # the stand-in has no bicycle to change
    assert "has no set_bicycle" in capsys.readouterr().err


def test_training_envs_emit_only_the_training_keys():
    """The trainer's default env factory (workers and validation) asks make_env for TRAINING_KEYS:
    no front-contact search, and only those keys (plus reward and the done flags) in a step."""
    from whipple_rl.envs import TRAINING_KEYS

    env = default_env_factory("prop", seed=0)
    try:
        assert env.base_env._front is False
        td = env.rand_step(env.reset())
        assert set(td["next"].keys()) == set(TRAINING_KEYS) | {"reward", "done", "terminated", "truncated"}
    finally:
        env.close()


def test_nominal_fraction_leaves_that_share_of_rides_nominal():
    mixed = dataclasses.replace(PRESETS["default"], nominal_fraction=0.5)
    rng = np.random.default_rng(3)
    draws = [mixed.draw(rng) for _ in range(400)]
    nominal = [d for d in draws if d.bicycle == BicycleChange()]
    assert 0.4 < len(nominal) / len(draws) < 0.6
    for d in nominal:   # wholly nominal: drive, noise and pushes too
        assert d.drive == DriveChange() and d.noise_scale == 0.0 and d.pushes.pushes == ()
        assert d.bicycle.apply(BicycleParameters()) == BicycleParameters()
    drawn = [d for d in draws if d.bicycle != BicycleChange()]
    assert all(d.drive != DriveChange() and d.noise_scale > 0.0 for d in drawn)
    assert DomainRandomization.from_dict(mixed.to_dict()) == mixed
    # without it the draws are those of before (no extra number is taken from the generator)
    assert PRESETS["default"].draw(np.random.default_rng(5)) == dataclasses.replace(
        mixed, nominal_fraction=0.0).draw(np.random.default_rng(5))
    for bad in (1.0, -0.1, True, "half"):
        with pytest.raises(ValueError, match="nominal_fraction must be a number in"):
            DomainRandomization(nominal_fraction=bad)
