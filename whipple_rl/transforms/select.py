"""Keep only some keys in the env's output (fewer keys: cheaper ParallelEnv / collector copies)."""
from __future__ import annotations

from typing import Sequence

from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

ALWAYS = ("reward", "done", "terminated", "truncated")


class KeepKeys(Transform):
    """Drops every output entry but ``keys`` (and reward, done, terminated, truncated), after the
    other transforms used them. Put it last. Unlike TorchRL's SelectTransform it computes nothing
    per step but one ``select``."""

    def __init__(self, keys: Sequence[str]):
        keys = tuple(dict.fromkeys(keys))
        super().__init__(in_keys=list(keys), out_keys=list(keys))
        self.keys = keys
        self._select = keys + ALWAYS

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict.select(*self._select, strict=False)

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return tensordict_reset.select(*self._select, strict=False)

    def transform_observation_spec(self, observation_spec):
        missing = [k for k in self.keys if k not in observation_spec.keys(True)]
        if missing:
            raise ValueError(f"KeepKeys: {missing} are not output keys (have {list(observation_spec.keys(True))})")
        for key in list(observation_spec.keys(True, True)):
            if key not in self.keys:
                del observation_spec[key]
        return observation_spec
