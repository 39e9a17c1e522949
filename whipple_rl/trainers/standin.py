"""A tiny stand-in environment with the keys of the real bicycle env (a test double).

It lets the trainer be tested without the Exudyn bicycle: kinematic lateral offset y (m) and heading
error psi (rad) of a point driving at the reset speed v along a straight path, steered by the action
(steering set angle, rad, bounded by +-70 deg). Keys match ``whipple_rl.envs.make_env``:
``"observation"`` (float32, n_obs), ``"action"`` (1,), ``("next", "reward")``, ``"done"``,
``"terminated"`` (failure: |y| > eta_y), ``"truncated"`` (max_steps), ``"t0"`` (distance to the path, m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from whipple_rl.envs.env import SPEED_SAMPLING, draw_speed

STEER_LIMIT = math.radians(70.0)


@dataclass(frozen=True)
class StandinRanges:
    """Reset ranges of the stand-in: speed interval (m/s) and initial offset half-width (m)."""

    speed: tuple = (4.0, 4.0)
    offset: float = 0.2

    @classmethod
    def for_part(cls, k: int) -> "StandinRanges":
        if k not in (1, 2, 3, 4):
            raise ValueError(f"curriculum part must be 1..4, got {k!r}")
        return cls(speed=(4.0, 4.0) if k == 1 else (2.0, 7.0), offset=0.2 * k)

    @staticmethod
    def lerp(a: "StandinRanges", b: "StandinRanges", frac: float) -> "StandinRanges":
        f = float(frac)
        return StandinRanges(speed=tuple(x + f * (y - x) for x, y in zip(a.speed, b.speed)),
                             offset=a.offset + f * (b.offset - a.offset))


class StandinEnv(EnvBase):
    """Stand-in bicycle env (see module docstring). dt = 0.05 s per step."""

    def __init__(self, n_obs: int = 16, max_steps: int = 1200, seed: int | None = None,
                 eta_y: float = 3.5, nan_after: int | None = None, speed_sampling: str = "uniform") -> None:
        """nan_after: rewards become NaN after this many steps of this instance (tests);
        speed_sampling: "uniform" or "arcsine", as ``WhippleBicycleEnv``'s."""
        super().__init__(batch_size=torch.Size([]))
        self.n_obs, self.max_steps, self.eta_y, self.dt = int(n_obs), int(max_steps), float(eta_y), 0.05
        self.nan_after = nan_after
        if speed_sampling not in SPEED_SAMPLING:
            raise ValueError(f"speed_sampling must be one of {SPEED_SAMPLING}, got {speed_sampling!r}")
        self.speed_sampling = speed_sampling
        self.observation_spec = Composite(
            observation=Unbounded(shape=(self.n_obs,), dtype=torch.float32),
            t0=Unbounded(shape=(1,), dtype=torch.float32))
        self.action_spec = Bounded(-STEER_LIMIT, STEER_LIMIT, shape=(1,), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)
        self.done_spec = Composite(**{k: Categorical(2, shape=(1,), dtype=torch.bool)
                                      for k in ("done", "terminated", "truncated")})
        self.ranges = StandinRanges.for_part(1)
        self.reset_count = 0
        self._rng = np.random.default_rng(seed)
        self._y = self._psi = self._v = 0.0
        self._t = 0
        self._total_steps = 0

    def set_reset_ranges(self, ranges: StandinRanges) -> None:
        """Reset ranges for the following resets."""
        self.ranges = ranges

    def get_reset_ranges(self) -> StandinRanges:
        return self.ranges

    def _obs(self) -> TensorDict:
        o = np.zeros(self.n_obs, dtype=np.float32)
        o[0], o[1], o[2] = self._y, math.cos(self._psi), math.sin(self._psi)
        o[3] = self._v
        return TensorDict(observation=torch.from_numpy(o),
                          t0=torch.tensor([abs(self._y)], dtype=torch.float32), batch_size=[])

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        r = self.ranges
        self._v = draw_speed(self._rng, r.speed, self.speed_sampling)
        self._y = float(self._rng.uniform(-r.offset, r.offset))
        self._psi = float(self._rng.uniform(-0.05, 0.05))
        self._t = 0
        self.reset_count += 1
        td = self._obs()
        td.set("done", torch.zeros(1, dtype=torch.bool))
        td.set("terminated", torch.zeros(1, dtype=torch.bool))
        td.set("truncated", torch.zeros(1, dtype=torch.bool))
        return td

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        steer = float(tensordict.get("action").reshape(-1)[0].clamp(-STEER_LIMIT, STEER_LIMIT))
        self._psi += self.dt * self._v * math.tan(steer) / 1.0 + float(self._rng.normal(0.0, 0.01))
        self._y += self.dt * self._v * math.sin(self._psi)
        self._t += 1
        self._total_steps += 1
        failed = abs(self._y) > self.eta_y
        trunc = (not failed) and self._t >= self.max_steps
        reward = 0.0 if failed else 1.0 - abs(self._y) / self.eta_y
        if self.nan_after is not None and self._total_steps > self.nan_after:
            reward = float("nan")
        td = self._obs()
        td.set("reward", torch.tensor([reward], dtype=torch.float32))
        td.set("done", torch.tensor([failed or trunc]))
        td.set("terminated", torch.tensor([failed]))
        td.set("truncated", torch.tensor([trunc]))
        return td

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)


def make_standin_env(settings: str = "prop", seed: int | None = None, **kwargs) -> StandinEnv:
    """Factory with the signature of ``whipple_rl.envs.make_env`` (settings only sets n_obs, the
    length of its observation layout)."""
    from whipple_rl.settings import get_settings

    kwargs.setdefault("n_obs", get_settings(settings).n_obs)
    return StandinEnv(seed=seed, **kwargs)


def standin_config(out_dir, total_steps: int = 2000, **overrides):
    """A small TrainConfig on the stand-in env (tests, docs): tiny networks, 1 worker, short
    validation rides, short episodes (max_steps 200, n_max 200)."""
    from .presets import PRESETS
    from .trainer import TrainConfig

    preset = overrides.pop("preset", PRESETS["fast"].with_(
        name="fast", hidden=(16, 16), batch_size=32, init_random_frames=200, workers=1, collector="parallel",
        frames_per_batch=50, buffer_size=20_000, utd=0.25))
    env_kwargs = overrides.pop("env_kwargs", {"max_steps": 200})
    base = dict(settings="prop", seed=0, total_steps=total_steps, out_dir=str(out_dir), preset=preset,
                env_factory=make_standin_env, env_kwargs=env_kwargs, for_part=StandinRanges.for_part,
                lerp=StandinRanges.lerp, n_max=200, min_gap=400, val_rides=3, val_ride_steps=60, n_dec=500,
                progress=False, log_every=500, checkpoint_every=1000)
    base.update(overrides)
    return TrainConfig(**base)
