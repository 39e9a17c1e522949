"""A user-composed transform (the example of docs/custom-transforms.md): a curvature preview.

Kept in step with the docs page: the class below is the one shown there.
"""
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs.transforms import Transform
from torchrl.envs.utils import check_env_specs

from whipple_rl.bicycle import minimal_state
from whipple_rl.envs import make_env
from whipple_rl.paths import Arc, Line, Path
from whipple_rl.transforms import ObservationVector, find_base_env


class CurvaturePreview(Transform):
    """Writes "kappa_P" (n+1,): path curvature (1/m) at path_s + i * spacing, i = 0..n."""

    def __init__(self, n: int = 4, spacing: float = 2.0):
        super().__init__(in_keys=["path_s"], out_keys=["kappa_P"])
        self.n, self.spacing = n, spacing

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        path = find_base_env(self).path              # the path lives on the base env
        s = next_tensordict.get("path_s").item() + self.spacing * np.arange(self.n + 1)
        kappa = np.asarray(path.curvature(s), dtype=np.float32)
        next_tensordict.set("kappa_P", torch.from_numpy(kappa))
        return next_tensordict

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)          # observations are needed after reset too

    def transform_observation_spec(self, observation_spec):
        observation_spec["kappa_P"] = Unbounded(shape=(self.n + 1,), dtype=torch.float32)
        return observation_spec


def make_curvature_env(**kwargs):
    env = make_env("prop", **kwargs)
    env.append_transform(CurvaturePreview(n=4, spacing=2.0))
    env.append_transform(ObservationVector(["observation", "kappa_P"], "observation_kappa"))
    return env


def test_curvature_preview_on_line_then_arc():
    R = 8.0
    path = Path.from_elements([Line(3.0), Arc(-R, math.pi)], start=(0.0, 0.0), heading=0.0)
    env = make_curvature_env(path=path, initial_state=minimal_state(speed=4.0))
    td = env.reset()
    # s = 0, 2 on the line (curvature 0), s = 4, 6, 8 on the right-hand arc (curvature -1/R)
    np.testing.assert_allclose(td["kappa_P"].numpy(), [0.0, 0.0, -1 / R, -1 / R, -1 / R], atol=1e-6)
    assert td["observation_kappa"].shape == (21,)
    torch.testing.assert_close(td["observation_kappa"][:16], td["observation"])


def test_curvature_env_specs_and_random_paths():
    env = make_curvature_env(seed=0)
    check_env_specs(env)
    r = env.rollout(5)
    assert r["next", "kappa_P"].shape == (5, 5)
    assert torch.all(r["next", "kappa_P"].abs() <= 1 / 8.0 + 1e-6)  # radius >= 8 m in the curriculum
