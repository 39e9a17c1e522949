"""q -> q': the yaw angle as a unit vector [cos yaw, sin yaw] (paper eq. 2)."""
from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ._common import get_entry, set_entry, unbounded


class YawUnitVector(Transform):
    """Writes ``out_key`` (11,) = [x_P, y_P, cos yaw, sin yaw, roll, ..., theta_F_rate] from ``in_key``
    q (10,) = [x_P, y_P, yaw, roll, ...]. The input q is kept. Works on any batch shape."""

    def __init__(self, in_key: str = "q", out_key: str = "q_prime", yaw_index: int = 2):
        super().__init__(in_keys=[in_key], out_keys=[out_key])
        self.yaw_index = int(yaw_index)
        self._in_key, self._out_key = in_key, out_key

    def _apply_transform(self, q: torch.Tensor) -> torch.Tensor:
        i = self.yaw_index
        yaw = q[..., i:i + 1]
        return torch.cat([q[..., :i], torch.cos(yaw), torch.sin(yaw), q[..., i + 1:]], dim=-1)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        q = get_entry(next_tensordict, self._in_key)
        if q.ndim == 1 and q.dtype == torch.float32:  # one env, per step: numpy is cheaper here
            a = q.numpy()
            i = self.yaw_index
            out = np.empty(a.shape[0] + 1, dtype=np.float32)
            out[:i] = a[:i]
            out[i] = math.cos(a[i])
            out[i + 1] = math.sin(a[i])
            out[i + 2:] = a[i + 1:]
            set_entry(next_tensordict, self._out_key, torch.from_numpy(out))
        else:
            next_tensordict.set(self._out_key, self._apply_transform(q))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        spec = observation_spec[self.in_keys[0]]
        observation_spec[self.out_keys[0]] = unbounded(spec.shape[-1] + 1, spec.dtype, like=spec)
        return observation_spec
