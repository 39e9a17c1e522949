"""Gymnasium adapter: ``gymnasium.make("WhippleBicycle-v0", settings="prop")``, numpy in and out.

The same task as ``make_env(settings)`` (it wraps that TorchRL env), so Stable-Baselines3 and other
Gymnasium users can train on it. Registered on ``import whipple_rl.envs`` (and by ``register_envs``,
named in pyproject's ``gymnasium.envs`` entry point); ``gymnasium.make("whipple_rl.envs:WhippleBicycle-v0")``
imports and registers in one go.
"""
from __future__ import annotations

import math
from typing import Any, Optional

import gymnasium as gym
import numpy as np

ENV_ID = "WhippleBicycle-v0"

#: step-output keys copied into ``info`` (python scalars)
INFO_KEYS = ("t0", "t0_rear", "t0_front", "path_s", "speed", "time", "ride_step", "window_step",
             "full_windows", "window_end", "window_full", "solver_failed", "action_clipped", "clip_count")


def register_envs() -> None:
    """Register ``WhippleBicycle-v0`` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="whipple_rl.envs.gym_adapter:WhippleBicycleGymEnv")


def _scalar(t):
    v = t.reshape(-1)[0].item()
    return v


class WhippleBicycleGymEnv(gym.Env):
    """Gymnasium view of ``make_env(settings, **kwargs)``.

    observation: float32 (16,) or (15,) (alt1), the paper's state vector, or (12,) the path-relative
    state of ``rel`` (``whipple_rl.settings.feature_names``); action: float32 (1,),
    steering set angle in rad in [-70, 70] deg. ``reset(options=...)`` accepts the env's reset options
    (path, speed, initial_state, max_episode_steps); they stay in effect for later resets, as with
    ``set_reset_options``. ``info`` holds distances, counters and flags (see INFO_KEYS).
    """

    metadata = {"render_modes": []}

    def __init__(self, settings: str = "prop", render_mode: Optional[str] = None, **kwargs: Any):
        import torch  # noqa: F401  (heavy imports only when an env is made)

        from ..settings import get_settings
        from .env import STEER_LIMIT
        from .factory import make_env

        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported (no rendering)")
        self.settings = get_settings(settings)
        self.env = make_env(self.settings, **kwargs)
        n = self.settings.n_obs
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-np.float32(STEER_LIMIT), np.float32(STEER_LIMIT), shape=(1,),
                                           dtype=np.float32)
        self._td = None
        self._seeded = False

    @property
    def path(self):
        """The path of the current ride."""
        return self.env.base_env.path

    def _info(self, td) -> dict:
        return {k: _scalar(td.get(k)) for k in INFO_KEYS if k in td.keys()}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None or not self._seeded:
            # seed the torch env's generator from Gymnasium's (seed=None: fresh entropy)
            self.env.set_seed(int(self.np_random.integers(0, 2**31 - 1)))
            self._seeded = True
        if options:
            unknown = set(options) - {"path", "speed", "initial_state", "max_episode_steps"}
            if unknown:
                raise ValueError(f"unknown reset options {sorted(unknown)}; valid: path, speed, "
                                 "initial_state, max_episode_steps")
            self.env.base_env.set_reset_options(**options)
        td = self.env.reset()
        self._td = td
        return td.get("observation").numpy().copy(), self._info(td)

    def step(self, action):
        import torch

        if self._td is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float32)
        if a.shape == ():
            a = a.reshape(1)
        td = self._td.set("action", torch.from_numpy(a))
        td = self.env.step(td)
        nxt = td.get("next")
        self._td = nxt.exclude("reward", "done", "terminated", "truncated")
        obs = nxt.get("observation").numpy().copy()
        return (obs, float(_scalar(nxt.get("reward"))), bool(_scalar(nxt.get("terminated"))),
                bool(_scalar(nxt.get("truncated"))), self._info(nxt))

    def close(self):
        self.env.close()
        super().close()
