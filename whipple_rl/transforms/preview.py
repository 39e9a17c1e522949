"""The path preview t_P (paper section 3.2): lateral offsets of points ahead on the path (and, for
``relcurv``, the path's curvature kappa_P at those points)."""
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


class PathPreview(Transform):
    """Writes ``out_key`` t_P (n+1,) = [t_P0, ..., t_Pn].

    t_Pi is the projection of the vector from the rear contact point P to the path point at arc length
    ``path_s + i * ds`` onto the lateral (y) axis of the frame C (x along the yaw direction, z up),
    i.e. positive when the point lies to the left of the bicycle. ``path_s`` is the arc length of
    P_P0, the path point nearest P, computed by the base env. ``ds = speed * 0.4 s`` for
    ``spacing="velocity"`` or a constant in m.

    With ``curvature_key`` it also writes there kappa_P (n+1,): the path's signed curvature (1/m, > 0
    turning left) at the same points, 0 beyond the end of an open path; it does not change when the
    ground plane is moved or turned.

    The path is a python object of the base env (``env.path``); the transform reads it from there,
    so it works only attached to an env (one path per env; each ParallelEnv worker has its own).
    """

    def __init__(self, n: int = N_PREVIEW, spacing="velocity", preview_time: float = PREVIEW_TIME,
                 out_key: str = "t_P", curvature_key: str | None = None):
        if not (spacing == "velocity" or (isinstance(spacing, (int, float)) and not isinstance(spacing, bool)
                                          and spacing > 0)):
            raise ValueError(f"spacing must be 'velocity' or a positive distance in m, got {spacing!r}")
        if int(n) < 0:
            raise ValueError(f"n must be >= 0, got {n!r}")
        super().__init__(in_keys=["path_s", "rear_contact", "q", "speed"],
                         out_keys=[out_key] + ([curvature_key] if curvature_key else []))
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
        s0 = next_tensordict.get("path_s").item()
        ds = preview_spacing(self.spacing, next_tensordict.get("speed").item(), self.preview_time)
        t_p = _preview(path, s0, next_tensordict.get("rear_contact").tolist(), next_tensordict.get("q")[2].item(), ds,
                       n=self.n)
        if len(self.out_keys) > 1:
            kappa = path.curvature(s0 + ds * np.arange(self.n + 1))
            next_tensordict.set(self.out_keys[1], torch.as_tensor(kappa, dtype=FLOAT))
        return next_tensordict.set(self.out_keys[0], torch.as_tensor(t_p, dtype=FLOAT))

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        like = observation_spec["q"]
        for key in self.out_keys:
            observation_spec[key] = unbounded(self.n + 1, FLOAT, like=like)
        return observation_spec
