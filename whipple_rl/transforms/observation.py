"""The observation vector in the paper's order: q (or q'), then t_P (eq. 3)."""
from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ._common import unbounded


class ObservationVector(Transform):
    """Concatenates ``in_keys`` (in the given order, never sorted) along the last dim into ``out_key``.

    ``make_env`` uses ``ObservationVector(["q_prime", "t_P"])`` (16 values) or ``(["q", "t_P"])`` (15).
    The inputs are kept in the tensordict.
    """

    def __init__(self, in_keys: Sequence[str] = ("q_prime", "t_P"), out_key: str = "observation"):
        super().__init__(in_keys=list(in_keys), out_keys=[out_key])

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        values = [next_tensordict.get(key) for key in self.in_keys]
        return next_tensordict.set(self.out_keys[0], torch.cat(values, dim=-1))

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        missing = [k for k in self.in_keys if k not in observation_spec.keys(True)]
        if missing:
            raise ValueError(f"ObservationVector: keys {missing} are not in the observation spec "
                             f"(have {list(observation_spec.keys(True))}); put the transforms that "
                             "write them before this one")
        specs = [observation_spec[k] for k in self.in_keys]
        n = sum(s.shape[-1] for s in specs)
        observation_spec[self.out_keys[0]] = unbounded(n, specs[0].dtype, like=specs[0])
        return observation_spec
