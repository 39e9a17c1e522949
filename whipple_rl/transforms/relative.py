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
from torchrl.envs.transforms import Transform

from ._common import find_base_env, unbounded

#: entries of q (the base env's minimal coordinates) that ``PathRelativeState`` keeps
KEPT = [3, 4, 7, 8]   # roll, steer, roll_rate, steer_rate
YAW = 2


def wrap_angle(angle):
    """``angle`` (rad, float or array) wrapped to (-pi, pi]."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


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
        path = find_base_env(self).path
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
        observation_spec[self.out_keys[0]] = unbounded(7, like.dtype, like=like)
        return observation_spec
