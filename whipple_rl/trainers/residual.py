"""Residual learning: the agent learns a bounded correction to the LQR baseline's steering.

With ``TrainConfig.residual_lqr_deg = b`` (``whipple-rl train --residual-lqr b``) the agent's action
is no longer the steering set angle itself but a correction in [-b, b] deg that is added to the
gain-scheduled LQR's (``whipple_rl.control``), the sum clipped to the paper's +-70 deg:

    delta_set = clip(delta_LQR(obs) + correction(obs), -70 deg, 70 deg)

The env of the run gets a :class:`ResidualAction` transform that does the addition (the replay
buffer, the critics and the validation rides see the correction); the deployed and exported agent
is a :class:`ResidualActor`, the same sum as one torch module (``LQRModule`` + the actor network),
so every command rides it like any other policy of its settings. A correction of 0 is the LQR, so
the agent starts as a rider that already follows the path and learns where the linear design
falls short (residual policy learning: Johannink et al. 2019, Silver et al. 2018).

With ``TrainConfig.residual_penalty = w`` (``--residual-penalty w``) each training step's reward is
lowered by ``w * (correction / bound)^2``: a correction has to buy that much closeness to the path,
so where the LQR is already as good as it gets the agent learns to leave it alone. 0 (the default):
the reward of the settings unchanged.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import Bounded
from torchrl.envs.transforms import Transform

from .agent import STEER_LIMIT

#: the prior of a residual agent (the name stored in the deployed record)
RESIDUAL_PRIOR = "lqr"
#: the entry of the env's step input (after ``ResidualAction``) that holds the agent's correction (rad)
CORRECTION_KEY = "residual_correction"


def check_bound(bound_deg) -> float:
    """``bound_deg`` (deg) as a float in (0, 140]; ``ValueError`` otherwise."""
    if isinstance(bound_deg, bool) or not isinstance(bound_deg, (int, float)) or not 0 < float(bound_deg) <= 140:
        raise ValueError(f"the residual bound must be a number of degrees in (0, 140], got {bound_deg!r}")
    return float(bound_deg)


def check_penalty(penalty) -> float:
    """``penalty`` (reward per squared unit correction) as a finite float >= 0; ``ValueError`` otherwise."""
    if isinstance(penalty, bool) or not isinstance(penalty, (int, float)) or not math.isfinite(penalty) \
            or penalty < 0:
        raise ValueError(f"the residual penalty must be a finite number >= 0, got {penalty!r}")
    return float(penalty)


def check_residual(settings, bound_deg) -> float:
    """Refuse a residual run before it starts: ``ValueError`` for a bound outside (0, 140] deg or for
    settings whose LQR cannot be a torch module (``alt2``: ``lqr_module``). Returns the bound."""
    from whipple_rl.control.lqr_module import lqr_module

    bound = check_bound(bound_deg)
    lqr_module(settings)
    return bound


class ResidualAction(Transform):
    """The action going into the env is ``clip(prior(observation) + action, -limit, limit)``.

    ``prior``: a policy (numpy obs [..., n_obs] -> steering set angle [...] in rad, e.g.
    ``whipple_rl.control.load_lqr(settings)``) called on the transformed ``observation``; ``bound``
    (rad): the correction's bound, which becomes the env's action spec; ``limit`` (rad): the steering
    set angle's bound. The rollout keeps the correction under "action". ``penalty`` w >= 0: the
    step's ``reward`` is lowered by ``w * (correction / bound)^2`` (0: unchanged).
    """

    def __init__(self, prior: Callable, bound: float, limit: float = STEER_LIMIT, penalty: float = 0.0) -> None:
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        if not 0 < bound <= 2 * limit:
            raise ValueError(f"bound must be in (0, {2 * limit}] rad, got {bound!r}")
        self.prior = prior
        self.bound = float(bound)
        self.limit = float(limit)
        self.penalty = check_penalty(penalty)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        obs = tensordict.get("observation")
        with warnings.catch_warnings():   # a prior's warnings (e.g. a clamped speed) at every step are noise
            warnings.simplefilter("ignore", RuntimeWarning)
            prior = self.prior(obs.detach().cpu().numpy())
        prior = torch.as_tensor(prior, dtype=action.dtype).reshape(action.shape)
        if self.penalty:   # the env's step sees the sum as "action": keep the correction for _step
            tensordict.set(CORRECTION_KEY, action)
        return tensordict.set("action", (prior + action).clamp(-self.limit, self.limit))

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self.penalty:   # ``tensordict`` is the step's input after _inv_call
            cost = self.penalty * (tensordict.get(CORRECTION_KEY) / self.bound).square()
            next_tensordict.set("reward", next_tensordict.get("reward") - cost.to(next_tensordict.get("reward").dtype))
        return next_tensordict

    def transform_action_spec(self, action_spec):
        action_spec["action"] = Bounded(-self.bound, self.bound, shape=action_spec["action"].shape,
                                        dtype=action_spec["action"].dtype)
        return action_spec


@dataclass(frozen=True)
class ResidualEnvFactory:
    """An env factory (``factory(settings, seed=..., **kwargs)``) whose envs take the correction of a
    residual agent: ``base``'s env with ``ResidualAction(load_lqr(settings), radians(bound_deg),
    penalty=penalty)`` appended. Picklable when ``base`` is (the collector's workers build their envs
    with it)."""

    base: Callable
    bound_deg: float
    penalty: float = 0.0

    def __call__(self, settings, seed=None, **kwargs):
        from whipple_rl.control import load_lqr

        env = self.base(settings, seed=seed, **kwargs)
        # clamp: in a crash the observed speed leaves the schedule (the wheel can even turn backwards)
        prior = load_lqr(settings, out_of_range="clamp")
        env.append_transform(ResidualAction(prior, math.radians(check_bound(self.bound_deg)), penalty=self.penalty))
        return env


class ResidualActor(nn.Module):
    """obs [..., n_obs] (float32) -> clip(prior(obs) + correction(obs), -limit, limit) [..., 1] (rad):
    the deployed residual agent, ``prior`` an ``LQRModule`` and ``correction`` the trained actor
    (both torch modules mapping obs to [..., 1] rad)."""

    def __init__(self, prior: nn.Module, correction: nn.Module, limit: float = STEER_LIMIT) -> None:
        super().__init__()
        self.prior = prior
        self.correction = correction
        self.limit = float(limit)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return (self.prior(obs) + self.correction(obs)).clamp(-self.limit, self.limit)


def residual_actor(correction: nn.Module, settings: str) -> ResidualActor:
    """The deployed residual agent of ``settings``: the LQR baseline as a module plus ``correction``."""
    from whipple_rl.control.lqr_module import lqr_module

    return ResidualActor(lqr_module(settings), correction).eval().requires_grad_(False)
