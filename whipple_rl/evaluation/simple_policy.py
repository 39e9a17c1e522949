"""Hand-written policies: a last-resort fallback for the demo and fixtures for the tests.

Both follow the policy contract (docs/dev/contracts.md): ``__call__(obs[..., n_obs]) -> [...]``
(steering set angle, rad), ``.settings``, ``.feature_names``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SteerIntoLeanPolicy:
    """delta_set = k_roll (roll - roll_ref) + k_roll_rate roll_rate, roll_ref = k_path t_P3 (rad, m).

    Steering into the lean keeps the bicycle upright; the small preview term leans it towards the
    path. Good enough to stay up at about 4-7 m/s; not a tuned controller (use ``lqr`` for that).
    """

    settings: str = "prop"
    k_roll: float = -2.0
    k_roll_rate: float = -0.3
    k_path: float = -0.05

    def __post_init__(self):
        from whipple_rl.settings import feature_names

        self.feature_names = feature_names(self.settings)
        self._roll = self.feature_names.index("roll")
        self._roll_rate = self.feature_names.index("roll_rate")
        self._t3 = self.feature_names.index("t_P3")

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        roll_ref = self.k_path * obs[..., self._t3]
        return self.k_roll * (obs[..., self._roll] - roll_ref) + self.k_roll_rate * obs[..., self._roll_rate]


@dataclass
class ConstantSteerPolicy:
    """delta_set = ``angle`` (rad) whatever the observation (0: hands off; large: steers hard and falls)."""

    angle: float = 0.0
    settings: str = "prop"

    def __post_init__(self):
        from whipple_rl.settings import feature_names

        self.feature_names = feature_names(self.settings)

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=float)
        return np.full(obs.shape[:-1], float(self.angle))
