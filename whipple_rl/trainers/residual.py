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

With ``TrainConfig.residual_speed_power = p`` (``--residual-speed-power p``) the correction's
authority is scheduled on the speed, as the LQR's gains are: the network's correction c is applied
as ``speed_scale(v, p) * c`` with ``speed_scale(v, p) = min(1, v / 7 m/s) ** p`` (v the observed
speed, 7 m/s the top of the paper's range), so at 2 m/s and p = 2 at most 8 % of the bound. Where the
LQR is already close (slow riding) a network's small errors then cost little; at 7 m/s the full
bound is available. 0 (the default): the same bound at every speed. It needs settings whose
observation holds ``"speed"`` (``rel``, ``relcurv``, ...).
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
#: the speed (m/s) from which a speed-scheduled correction has its full bound
SPEED_REF = 7.0
#: the observation feature the speed schedule reads (m/s)
SPEED_FEATURE = "speed"


def speed_scale(speed: torch.Tensor, power: float) -> torch.Tensor:
    """The share of the correction applied at ``speed`` (m/s, a tensor): ``min(1, max(0, v) / SPEED_REF) ** power``
    (1 everywhere for power 0)."""
    return (speed.clamp(min=0.0) / SPEED_REF).clamp(max=1.0) ** float(power)


def speed_index(settings) -> int:
    """Index of the observed speed in the observation of ``settings``; ``ValueError`` naming the layout
    when it has none (the speed schedule needs it)."""
    from whipple_rl.settings import feature_names

    names = feature_names(settings)
    if SPEED_FEATURE not in names:
        raise ValueError(f"a speed-scheduled correction needs the observed speed, but the observation of "
                         f"{settings!r} is {', '.join(names)} (use rel, relcurv or other settings with 'speed')")
    return names.index(SPEED_FEATURE)


def check_speed_power(power) -> float:
    """``power`` (exponent of the speed schedule) as a finite float in [0, 8]; ``ValueError`` otherwise."""
    if isinstance(power, bool) or not isinstance(power, (int, float)) or not math.isfinite(power) \
            or not 0 <= power <= 8:
        raise ValueError(f"the residual speed power must be a number in [0, 8], got {power!r}")
    return float(power)


def _check_schedule(speed_power, speed_at: int | None) -> float:
    """The checked power of a speed schedule that reads the speed at index ``speed_at`` of the observation."""
    power = check_speed_power(speed_power)
    if power and speed_at is None:
        raise ValueError("a speed-scheduled correction needs speed_at, the index of the speed in the observation")
    return power


def _scheduled(correction: torch.Tensor, obs: torch.Tensor, power: float, speed_at: int | None) -> torch.Tensor:
    """``correction`` (rad) times ``speed_scale`` of the speed ``obs[..., speed_at]``; as it is for power 0."""
    if not power:
        return correction
    return correction * speed_scale(obs[..., speed_at:speed_at + 1], power).to(correction.dtype)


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
    step's ``reward`` is lowered by ``w * (correction / bound)^2`` (0: unchanged). ``speed_power`` p
    with ``speed_at`` (the index of the speed in the observation): the correction is applied as
    ``speed_scale(v, p) * correction`` (p = 0: as it is).
    """

    def __init__(self, prior: Callable, bound: float, limit: float = STEER_LIMIT, penalty: float = 0.0,
                 speed_power: float = 0.0, speed_at: int | None = None) -> None:
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        if not 0 < bound <= 2 * limit:
            raise ValueError(f"bound must be in (0, {2 * limit}] rad, got {bound!r}")
        self.prior = prior
        self.bound = float(bound)
        self.limit = float(limit)
        self.penalty = check_penalty(penalty)
        self.speed_power = _check_schedule(speed_power, speed_at)
        self.speed_at = speed_at

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        obs = tensordict.get("observation")
        with warnings.catch_warnings():   # a prior's warnings (e.g. a clamped speed) at every step are noise
            warnings.simplefilter("ignore", RuntimeWarning)
            prior = self.prior(obs.detach().cpu().numpy())
        prior = torch.as_tensor(prior, dtype=action.dtype).reshape(action.shape)
        if self.penalty:   # the env's step sees the sum as "action": keep the correction for _step
            tensordict.set(CORRECTION_KEY, action)
        action = _scheduled(action, obs, self.speed_power, self.speed_at)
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
    penalty=penalty, speed_power=speed_power)`` appended. Picklable when ``base`` is (the collector's
    workers build their envs with it)."""

    base: Callable
    bound_deg: float
    penalty: float = 0.0
    speed_power: float = 0.0

    def __call__(self, settings, seed=None, **kwargs):
        from whipple_rl.control import load_lqr

        env = self.base(settings, seed=seed, **kwargs)
        # clamp: in a crash the observed speed leaves the schedule (the wheel can even turn backwards)
        prior = load_lqr(settings, out_of_range="clamp")
        at = speed_index(settings) if self.speed_power else None
        env.append_transform(ResidualAction(prior, math.radians(check_bound(self.bound_deg)), penalty=self.penalty,
                                            speed_power=self.speed_power, speed_at=at))
        return env


class ResidualActor(nn.Module):
    """obs [..., n_obs] (float32) -> clip(prior(obs) + s * correction(obs), -limit, limit) [..., 1] (rad):
    the deployed residual agent, ``prior`` an ``LQRModule`` and ``correction`` the trained actor
    (both torch modules mapping obs to [..., 1] rad); s = ``speed_scale(obs[..., speed_at], speed_power)``
    (1 for ``speed_power`` 0)."""

    def __init__(self, prior: nn.Module, correction: nn.Module, limit: float = STEER_LIMIT,
                 speed_power: float = 0.0, speed_at: int | None = None) -> None:
        super().__init__()
        self.prior = prior
        self.correction = correction
        self.limit = float(limit)
        self.speed_power = _check_schedule(speed_power, speed_at)
        self.speed_at = speed_at

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        correction = _scheduled(self.correction(obs), obs, self.speed_power, self.speed_at)
        return (self.prior(obs) + correction).clamp(-self.limit, self.limit)


def residual_actor(correction: nn.Module, settings: str, speed_power: float = 0.0) -> ResidualActor:
    """The deployed residual agent of ``settings``: the LQR baseline as a module plus ``correction``,
    scheduled on the speed with ``speed_power`` (0: not scheduled)."""
    from whipple_rl.control.lqr_module import lqr_module

    at = speed_index(settings) if check_speed_power(speed_power) else None
    return ResidualActor(lqr_module(settings), correction, speed_power=speed_power,
                         speed_at=at).eval().requires_grad_(False)
