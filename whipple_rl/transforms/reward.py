"""The path-following reward rho = chi1 rho_y + (1 - chi1) rho_roll (paper eqs. 4-7), optionally mixed
with a roll-rate part (not in the paper; its discussion suggests one)."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from ..settings import REWARD_SHAPES
from ._common import FLOAT, unbounded

ETA_Y = 3.5                 # distance threshold eta_y, m
ETA_ROLL = math.pi / 4.0    # roll threshold eta_roll (45 deg), rad
ETA_ROLL_RATE = 1.0         # roll-rate threshold of the roll-rate part, rad/s (it ends no ride)
SHARP_WIDTH = 0.2           # decay length of the "sharp" shape's exponential part, m (= the
                            # validation's success threshold of 0.2 m mean distance)


def rho_y(t0, shape: str = "linear", eta_y: float = ETA_Y):
    """Path part of the reward from the distance t0 (m), in [0, 1]: linear (eta_y - t0)/eta_y clipped
    to [0, 1] (eq. 5), Gaussian exp(-0.5 t0^2) (eq. 6), or "sharp" (not in the paper): the mean of the
    linear shape and exp(-t0 / SHARP_WIDTH). Near the path the sharp shape falls about 9 times as
    steeply as the linear one (2.6 against 0.29 per m), so centimetres of precision are worth more
    than exploration noise; far from it the linear half still leads back. Floats and tensors."""
    if shape == "linear":
        r = (eta_y - t0) / eta_y
        return r.clamp(0.0, 1.0) if torch.is_tensor(r) else min(1.0, max(0.0, r))
    if shape == "gaussian":
        return torch.exp(-0.5 * t0 * t0) if torch.is_tensor(t0) else math.exp(-0.5 * t0 * t0)
    if shape == "sharp":
        near = torch.exp(-t0 / SHARP_WIDTH) if torch.is_tensor(t0) else math.exp(-t0 / SHARP_WIDTH)
        return 0.5 * rho_y(t0, "linear", eta_y) + 0.5 * near
    raise ValueError(f"shape must be one of {', '.join(REWARD_SHAPES)}, got {shape!r}")


def rho_roll(roll, eta_roll: float = ETA_ROLL):
    """Roll part of the reward (eq. 7): (eta_roll - |roll|)/eta_roll clipped to [0, 1]; with the roll
    rate (rad/s) and ETA_ROLL_RATE, the roll-rate part."""
    if torch.is_tensor(roll):
        return ((eta_roll - roll.abs()) / eta_roll).clamp(0.0, 1.0)
    return min(1.0, max(0.0, (eta_roll - abs(roll)) / eta_roll))


class PathFollowingReward(Transform):
    """Writes ``reward`` (1,) = chi1 rho_y(t0) + (1 - chi1) rho_roll(roll) and ``t0`` (1,), the distance
    used (``t0_rear`` = d(P, P_P0) for distance="rear", ``t0_front`` = d(Q, P_Q0) for "front"). With
    ``roll_rate_weight`` w > 0 it is (1 - w) times that plus w rho_roll(roll rate, eta_roll_rate).

    Reads ``t0_rear``/``t0_front`` and ``q`` (roll q[3], roll rate q[7]) from the step output; pure torch, so it also
    recomputes rewards on stored (batched) data via ``forward``. The clipping to [0, 1] only matters
    for the front distance, which may exceed eta_y before the rear distance terminates the ride.
    """

    def __init__(self, distance: str = "rear", shape: str = "linear", chi1: float = 1.0,
                 eta_y: float = ETA_Y, eta_roll: float = ETA_ROLL, roll_index: int = 3,
                 roll_rate_weight: float = 0.0, eta_roll_rate: float = ETA_ROLL_RATE, roll_rate_index: int = 7):
        if distance not in ("rear", "front"):
            raise ValueError(f"distance must be 'rear' or 'front', got {distance!r}")
        if shape not in REWARD_SHAPES:
            raise ValueError(f"shape must be one of {', '.join(REWARD_SHAPES)}, got {shape!r}")
        if not 0.0 <= float(chi1) <= 1.0:
            raise ValueError(f"chi1 must be in [0, 1], got {chi1!r}")
        if not (eta_y > 0 and eta_roll > 0 and eta_roll_rate > 0 and 0.0 <= float(roll_rate_weight) < 1.0):
            raise ValueError(f"eta_y, eta_roll, eta_roll_rate must be > 0 and roll_rate_weight in [0, 1), got "
                             f"{eta_y!r}, {eta_roll!r}, {eta_roll_rate!r}, {roll_rate_weight!r}")
        self.distance_key = "t0_rear" if distance == "rear" else "t0_front"
        super().__init__(in_keys=[self.distance_key, "q"], out_keys=["reward", "t0"])
        self.distance = distance
        self.shape = shape
        self.chi1 = float(chi1)
        self.eta_y = float(eta_y)
        self.eta_roll = float(eta_roll)
        self.roll_index = int(roll_index)
        self.roll_rate_weight, self.eta_roll_rate = float(roll_rate_weight), float(eta_roll_rate)
        self.roll_rate_index = int(roll_rate_index)

    def compute(self, t0, roll, roll_rate=0.0):
        """The reward for distance t0 (m), roll angle (rad) and roll rate (rad/s), floats or tensors."""
        r = rho_y(t0, self.shape, self.eta_y)
        if self.chi1 < 1.0:
            r = self.chi1 * r + (1.0 - self.chi1) * rho_roll(roll, self.eta_roll)
        if self.roll_rate_weight > 0.0:
            r = (1.0 - self.roll_rate_weight) * r + self.roll_rate_weight * rho_roll(roll_rate, self.eta_roll_rate)
        return r

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        t0 = next_tensordict.get(self.distance_key)
        q = next_tensordict.get("q")
        roll, rate = q[..., self.roll_index:self.roll_index + 1], q[..., self.roll_rate_index:self.roll_rate_index + 1]
        next_tensordict.set("reward", self.compute(t0, roll, rate).to(FLOAT))
        return next_tensordict.set("t0", t0)

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset.set("t0", tensordict_reset.get(self.distance_key))
        return tensordict_reset

    def transform_reward_spec(self, reward_spec):
        return reward_spec  # the base env already declares reward (1,) float32

    def transform_observation_spec(self, observation_spec):
        observation_spec["t0"] = unbounded(1, FLOAT, like=observation_spec[self.distance_key])
        return observation_spec
