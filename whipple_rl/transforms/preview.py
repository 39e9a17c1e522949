"""The path preview t_P (paper section 3.2): lateral offsets of points ahead on the path."""
from __future__ import annotations

import math
import weakref

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ..settings import N_PREVIEW, PREVIEW_TIME
from ..paths import preview as _preview
from ..paths.preview import _lateral_offsets
from ._common import FLOAT, find_base_env, get_entry, set_entry, unbounded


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

    The path is a python object of the base env (``env.path``); the transform reads it from there,
    so it works only attached to an env (one path per env; each ParallelEnv worker has its own).
    """

    def __init__(self, n: int = N_PREVIEW, spacing="velocity", preview_time: float = PREVIEW_TIME,
                 out_key: str = "t_P"):
        if not (spacing == "velocity" or (isinstance(spacing, (int, float)) and not isinstance(spacing, bool)
                                          and spacing > 0)):
            raise ValueError(f"spacing must be 'velocity' or a positive distance in m, got {spacing!r}")
        if int(n) < 0:
            raise ValueError(f"n must be >= 0, got {n!r}")
        super().__init__(in_keys=["path_s", "rear_contact", "q", "speed"], out_keys=[out_key])
        self.n = int(n)
        self._out_key = out_key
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
        ref = self.__dict__.get("_source_env")
        env = ref() if ref is not None else None
        if env is None:  # resolved once per reset (a weak reference, dropped when pickled)
            env = find_base_env(self)
            self.__dict__["_source_env"] = weakref.ref(env)
        path = env.path
        q = get_entry(next_tensordict, "q")
        p = get_entry(next_tensordict, "rear_contact")
        (px, py), yaw = p.tolist(), q.numpy()[2].item()
        s0, speed = get_entry(next_tensordict, "path_s").item(), get_entry(next_tensordict, "speed").item()
        ds = preview_spacing(self.spacing, speed, self.preview_time)
        if math.isfinite(s0 + px + py + yaw + ds):
            t = _lateral_offsets(path, s0, px, py, yaw, ds, self.n, np.empty(self.n + 1, dtype=np.float32))
        else:  # compute() raises the explanatory ValueError
            t = self.compute(path, s0, (px, py), yaw, speed).astype(np.float32)
        set_entry(next_tensordict, self._out_key, torch.from_numpy(t))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        self.__dict__["_source_env"] = weakref.ref(find_base_env(self))  # re-resolve at each reset
        return self._call(tensordict_reset)

    def __getstate__(self):
        state = super().__getstate__()
        state.pop("_source_env", None)
        return state

    def set_container(self, container) -> None:
        self.__dict__.pop("_source_env", None)  # attached elsewhere: find the base env again
        super().set_container(container)

    def empty_cache(self) -> None:
        self.__dict__.pop("_source_env", None)
        super().empty_cache()

    def transform_observation_spec(self, observation_spec):
        like = observation_spec["q"]
        observation_spec[self.out_keys[0]] = unbounded(self.n + 1, FLOAT, like=like)
        return observation_spec
