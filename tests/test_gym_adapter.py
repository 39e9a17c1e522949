"""Gymnasium adapter: registration, numpy in and out, env_checker."""
import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import whipple_rl.envs  # noqa: F401  (registers WhippleBicycle-v0)
from whipple_rl.envs.gym_adapter import ENV_ID, WhippleBicycleGymEnv, register_envs
from whipple_rl.paths import Line, Path


@pytest.mark.parametrize("settings,n", [("prop", 16), ("alt1", 15)])
def test_make_and_check_env(settings, n):
    env = gymnasium.make(ENV_ID, settings=settings)
    assert env.observation_space.shape == (n,)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (n,)
    obs, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert isinstance(reward, float) and 0.0 <= reward <= 1.0
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    assert {"t0", "ride_step", "window_end", "solver_failed"} <= set(info)
    env.close()


def test_seeding_reproducible_and_options():
    env = WhippleBicycleGymEnv("prop")
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    path = Path.from_elements([Line(100.0)], start=(1.0, 2.0), heading=0.5)
    obs, info = env.reset(options={"path": path, "speed": 5.0, "initial_state": "reference",
                                   "max_episode_steps": 2})
    assert env.path is path and info["speed"] == pytest.approx(5.0, abs=1e-5)
    assert obs[0] == pytest.approx(1.0, abs=1e-5) and obs[2] == pytest.approx(math.cos(0.5), abs=1e-6)
    env.step(np.zeros(1, np.float32))
    *_, truncated, _ = env.step(np.zeros(1, np.float32))
    assert truncated
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"sped": 3.0})
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], np.float32))


def test_register_is_idempotent():
    register_envs()
    register_envs()
    assert ENV_ID in gymnasium.registry


def test_module_prefixed_id():
    env = gymnasium.make("whipple_rl.envs:WhippleBicycle-v0", settings="alt1")
    assert env.observation_space.shape == (15,)
    env.close()
