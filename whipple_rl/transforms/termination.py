"""Termination on path distance and roll angle (paper section 4.1) as a composable transform.

The base env already terminates at |roll| > eta_roll = 45 deg and d(P, P_P0) > eta_y = 3.5 m (it
must: those failures drive its resets and the paper's episode windows). ``PathTermination`` adds a
*stricter* criterion on top, e.g. to stop evaluation rides early; the base env's window counters do
not see it.
"""
from __future__ import annotations

import math

from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform


def failed(roll: float, t0: float, eta_y: float, eta_roll: float) -> bool:
    """The paper's failure test: |roll| > eta_roll (rad) or t0 > eta_y (m)."""
    return abs(roll) > eta_roll or t0 > eta_y


class PathTermination(Transform):
    """Sets ``terminated`` and ``done`` when |roll| > ``eta_roll`` or the distance (``t0_rear`` for
    distance="rear", ``t0_front`` for "front") > ``eta_y``."""

    def __init__(self, eta_y: float = 3.5, eta_roll: float = math.pi / 4, distance: str = "rear"):
        if distance not in ("rear", "front"):
            raise ValueError(f"distance must be 'rear' or 'front', got {distance!r}")
        if not (eta_y > 0 and eta_roll > 0):
            raise ValueError(f"eta_y and eta_roll must be > 0, got {eta_y!r}, {eta_roll!r}")
        self.distance_key = "t0_rear" if distance == "rear" else "t0_front"
        super().__init__(in_keys=[self.distance_key, "q"], out_keys=[])
        self.eta_y = float(eta_y)
        self.eta_roll = float(eta_roll)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        t0 = next_tensordict.get(self.distance_key)
        roll = next_tensordict.get("q")[..., 3:4]
        hit = (t0 > self.eta_y) | (roll.abs() > self.eta_roll)
        if hit.any():
            next_tensordict.set("terminated", next_tensordict.get("terminated") | hit)
            next_tensordict.set("done", next_tensordict.get("done") | hit)
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict
