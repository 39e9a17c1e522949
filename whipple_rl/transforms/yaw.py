"""q -> q': the yaw angle as a unit vector [cos yaw, sin yaw] (paper eq. 2)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ._common import unbounded


class YawUnitVector(Transform):
    """Writes ``out_key`` (11,) = [x_P, y_P, cos yaw, sin yaw, roll, ..., theta_F_rate] from ``in_key``
    q (10,) = [x_P, y_P, yaw, roll, ...]. The input q is kept. Works on any batch shape."""

    def __init__(self, in_key: str = "q", out_key: str = "q_prime", yaw_index: int = 2):
        super().__init__(in_keys=[in_key], out_keys=[out_key])
        self.yaw_index = int(yaw_index)

    def _apply_transform(self, q: torch.Tensor) -> torch.Tensor:
        i = self.yaw_index
        yaw = q[..., i:i + 1]
        return torch.cat([q[..., :i], torch.cos(yaw), torch.sin(yaw), q[..., i + 1:]], dim=-1)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        spec = observation_spec[self.in_keys[0]]
        observation_spec[self.out_keys[0]] = unbounded(spec.shape[-1] + 1, spec.dtype, like=spec)
        return observation_spec
