"""The path-relative state of the ``rel`` setting: heading error and lateral offset at P_P0.

Rolling on flat ground, neither the bicycle nor the path-following task changes when the ground
plane is moved or turned, or with the wheels' rotation angles. ``PathRelativeState`` keeps only what
the task depends on, so a ride on a moved and turned copy of a path gives the same observations.
"""
from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs.transforms import Transform

#: entries of q (the base env's minimal coordinates) that ``PathRelativeState`` keeps
KEPT = [3, 4, 7, 8]   # roll, steer, roll_rate, steer_rate
YAW = 2


def wrap_angle(angle):
    """``angle`` (rad, float or array) wrapped to (-pi, pi]."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


def path_of(transform: Transform):
    """The path (``whipple_rl.paths.Path``) of the base env that ``transform`` is attached to.

    RuntimeError when the transform is not attached to an env with a ``path`` (e.g. applied to
    replay-buffer data, where no path is known)."""
    env = transform.container
    while env is not None and hasattr(env, "base_env"):
        env = env.base_env
    path = getattr(env, "path", None)
    if path is None:
        raise RuntimeError(f"{type(transform).__name__} needs the path of its environment; attach it "
                           "to a TransformedEnv whose base env has a `path` attribute")
    return path


class PathRelativeState(Transform):
    """Writes ``out_key`` (7,) = [roll, steer, roll_rate, steer_rate, speed, heading_error, lateral_offset].

    roll, steer (rad) and their rates (rad/s) come from ``q``, speed (m/s) from ``speed``.
    heading_error = yaw - (heading of the path at P_P0), wrapped to (-pi, pi] (rad); lateral_offset =
    (P - P_P0) . n (m), n = the path's left normal at P_P0, so > 0 when P is left of the path.
    P_P0 is the path point at ``path_s`` (the arc length of the point nearest P, from the base env).
    Like ``PathPreview`` it reads the path from the base env, so it works only attached to an env.
    """

    def __init__(self, out_key: str = "q_rel"):
        super().__init__(in_keys=["q", "speed", "rear_contact", "path_s"], out_keys=[out_key])

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        q = next_tensordict.get("q")
        qn = q.numpy(force=True).astype(float)
        s0 = next_tensordict.get("path_s").numpy(force=True).astype(float)      # (..., 1)
        path = path_of(self)
        heading = np.asarray(path.heading(s0), dtype=float).reshape(s0.shape)
        p0 = np.asarray(path.position(s0[..., 0]), dtype=float).reshape(*s0.shape[:-1], 2)
        d = next_tensordict.get("rear_contact").numpy(force=True) - p0          # P - P_P0 in G
        lateral = d[..., 1:2] * np.cos(heading) - d[..., 0:1] * np.sin(heading)
        heading_error = wrap_angle(qn[..., YAW:YAW + 1] - heading)
        speed = next_tensordict.get("speed").numpy(force=True)
        state = np.concatenate([qn[..., KEPT], speed, heading_error, lateral], axis=-1)
        next_tensordict.set(self.out_keys[0], torch.as_tensor(state, dtype=q.dtype, device=q.device))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        like = observation_spec["q"]
        observation_spec[self.out_keys[0]] = Unbounded(shape=(*like.shape[:-1], 7), dtype=like.dtype,
                                                       device=like.device)
        return observation_spec
