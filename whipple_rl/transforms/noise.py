"""Gaussian sensor noise on the observation vector (domain randomisation, robustness rides)."""
from __future__ import annotations

from typing import Sequence

import torch
from torchrl.envs.transforms import Transform


class SensorNoise(Transform):
    """Adds ``scale * std * N(0, 1)`` to ``in_key`` (default "observation") at every step and reset.

    std: one standard deviation per feature, in the feature's SI unit (m, rad, rad/s; e.g.
    ``[whipple_rl.scenarios.sensor_std(n) for n in feature_names(settings)]``); scale: a factor on
    all of them (a public attribute: change it between rides). The noise is fresh at every step,
    drawn from the transform's own ``torch.Generator`` (``seed``). The spec is unchanged.
    """

    def __init__(self, std: Sequence[float], scale: float = 1.0, seed: int | None = None,
                 in_key: str = "observation"):
        super().__init__(in_keys=[in_key], out_keys=[in_key])
        std = torch.as_tensor(std, dtype=torch.float32)
        if std.ndim != 1 or not bool(torch.isfinite(std).all()) or bool((std < 0).any()):
            raise ValueError(f"SensorNoise.std must be a 1-D sequence of finite numbers >= 0, got {std.tolist()}")
        self.std = std
        self.scale = float(scale)
        if not self.scale >= 0.0:
            raise ValueError(f"SensorNoise.scale must be >= 0, got {scale!r}")
        self.generator = torch.Generator()
        self.generator.manual_seed(seed if seed is not None else torch.seed())

    def _apply_transform(self, obs: torch.Tensor) -> torch.Tensor:
        noise = torch.randn(obs.shape, generator=self.generator, dtype=obs.dtype)
        return obs + noise * (self.scale * self.std).to(obs.dtype)

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        spec = observation_spec[self.in_keys[0]]
        if spec.shape[-1] != self.std.numel():
            raise ValueError(f"SensorNoise: {self.in_keys[0]!r} has {spec.shape[-1]} features, "
                             f"std has {self.std.numel()}")
        return observation_spec
