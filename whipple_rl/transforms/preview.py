"""The path preview t_P (paper section 3.2): lateral offsets of points ahead on the path, and the
path's curvature at those points (kappa_P, the ``relcurv`` setting)."""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ..settings import N_PREVIEW, PREVIEW_TIME
from ..paths import preview as _preview
from ._common import FLOAT, find_base_env, unbounded


def preview_spacing(spacing, speed: float, preview_time: float = PREVIEW_TIME) -> float:
    """The preview distance ds in m: ``speed * preview_time`` for "velocity", else the constant."""
    if spacing == "velocity":
        return max(0.0, float(speed)) * float(preview_time)  # never look backwards
    return float(spacing)


def _check_preview(n, spacing) -> None:
    if not (spacing == "velocity" or (isinstance(spacing, (int, float)) and not isinstance(spacing, bool)
                                      and spacing > 0)):
        raise ValueError(f"spacing must be 'velocity' or a positive distance in m, got {spacing!r}")
    if int(n) < 0:
        raise ValueError(f"n must be >= 0, got {n!r}")


class PathPreview(Transform):
    """Writes ``out_key`` t_P (n+1,) = [t_P0, ..., t_Pn].

    t_Pi is the projection of the vector from the rear contact point P to the path point at arc length
    ``path_s + i * ds`` onto the lateral (y) axis of the frame C (x along the yaw direction, z up),
    i.e. positive when the point lies to the left of the bicycle. ``path_s`` is the arc length of
    P_P0, the path point nearest P, computed by the base env. ``ds = speed * 0.4 s`` for
    ``spacing="velocity"`` or a constant in m.

    The path is a python object of the base env (``env.path``); the transform reads it from there,
    so it works only attached to an env (one path per env; each ParallelEnv worker has its own).
    """

    def __init__(self, n: int = N_PREVIEW, spacing="velocity", preview_time: float = PREVIEW_TIME,
                 out_key: str = "t_P"):
        _check_preview(n, spacing)
        super().__init__(in_keys=["path_s", "rear_contact", "q", "speed"], out_keys=[out_key])
        self.n = int(n)
        self.spacing = spacing
        self.preview_time = float(preview_time)

    def compute(self, path, path_s: float, rear_contact, yaw: float, speed: float) -> np.ndarray:
        """t_P as a float64 array (n+1,) for one bicycle state (uses ``whipple_rl.paths.preview``)."""
        ds = preview_spacing(self.spacing, speed, self.preview_time)
        return _preview(path, float(path_s), rear_contact, float(yaw), ds, n=self.n)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if next_tensordict.batch_dims:
            raise RuntimeError("PathPreview works on one env's tensordict (batch size []); in a ParallelEnv "
                               "put it inside each worker's TransformedEnv")
        path = find_base_env(self).path
        t_p = self.compute(path, next_tensordict.get("path_s").item(), next_tensordict.get("rear_contact").tolist(),
                           next_tensordict.get("q")[2].item(), next_tensordict.get("speed").item())
        return next_tensordict.set(self.out_keys[0], torch.as_tensor(t_p, dtype=FLOAT))

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        like = observation_spec["q"]
        observation_spec[self.out_keys[0]] = unbounded(self.n + 1, FLOAT, like=like)
        return observation_spec


class PathCurvaturePreview(Transform):
    """Writes ``out_key`` kappa_P (n+1,) = [kappa_P0, ..., kappa_Pn]: the path's signed curvature (1/m,
    > 0 turning left) at the preview points P_Pi, arc length ``path_s + i * ds``, with the same ``ds``
    as ``PathPreview`` (``speed * 0.4 s`` for ``spacing="velocity"`` or a constant in m).

    Curvature is a property of the path alone (it does not change when the ground plane is moved or
    turned); beyond the end of an open path it is 0 (the straight extrapolation). Like ``PathPreview``
    it reads the path from the base env, so it works only attached to an env.
    """

    def __init__(self, n: int = N_PREVIEW, spacing="velocity", preview_time: float = PREVIEW_TIME,
                 out_key: str = "kappa_P"):
        _check_preview(n, spacing)
        super().__init__(in_keys=["path_s", "speed"], out_keys=[out_key])
        self.n, self.spacing, self.preview_time = int(n), spacing, float(preview_time)

    def compute(self, path, path_s: float, speed: float) -> np.ndarray:
        """kappa_P as a float64 array (n+1,) for one arc length ``path_s`` (m) and ``speed`` (m/s)."""
        ds = preview_spacing(self.spacing, speed, self.preview_time)
        return np.asarray(path.curvature(float(path_s) + ds * np.arange(self.n + 1)), dtype=float)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if next_tensordict.batch_dims:
            raise RuntimeError("PathCurvaturePreview works on one env's tensordict (batch size []); in a "
                               "ParallelEnv put it inside each worker's TransformedEnv")
        kappa = self.compute(find_base_env(self).path, next_tensordict.get("path_s").item(),
                             next_tensordict.get("speed").item())
        return next_tensordict.set(self.out_keys[0], torch.as_tensor(kappa, dtype=FLOAT))

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        like = observation_spec["speed"]
        observation_spec[self.out_keys[0]] = unbounded(self.n + 1, FLOAT, like=like)
        return observation_spec
