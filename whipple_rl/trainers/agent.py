"""SAC networks with TorchRL parts: TanhNormal actor, twin Q critics (SACLoss makes the targets and
tunes the entropy coefficient; CrossQLoss, with ``Preset.crossq``, does without targets), and the
deterministic actor used for validation and deployment."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, BatchRenorm1d, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import CrossQLoss, SACLoss, SoftUpdate

from ..settings import curvature_names
from .presets import Preset

#: steering set angle bound (rad), = whipple_rl.bicycle.STEER_SET_LIMIT
STEER_LIMIT = math.radians(70.0)


#: updates during which the CrossQ critics' batch renormalisation acts as plain batch normalisation
#: (``BatchRenorm1d``'s warm-up; 5000 updates are 20 000 steps at the ``fast`` preset's utd of 0.25)
CROSSQ_WARMUP_UPDATES = 5000


def _mlp(n_in: int, n_out: int, hidden: tuple[int, ...], layer_norm: bool = False,
         batch_renorm: bool = False) -> nn.Module:
    """ReLU MLP; with ``layer_norm`` each hidden layer is Linear -> LayerNorm -> ReLU; with
    ``batch_renorm`` (CrossQ's critics) Linear -> BatchRenorm1d -> ReLU, and a BatchRenorm1d of the
    input first."""
    norm = {}
    if layer_norm:
        norm = dict(norm_class=nn.LayerNorm, norm_kwargs=[{"normalized_shape": int(h)} for h in hidden])
    elif batch_renorm:
        norm = dict(norm_class=BatchRenorm1d,
                    norm_kwargs=[{"num_features": int(h), "warmup_steps": CROSSQ_WARMUP_UPDATES} for h in hidden])
    mlp = MLP(in_features=n_in, out_features=n_out, num_cells=list(hidden), activation_class=nn.ReLU, **norm)
    if batch_renorm:
        return nn.Sequential(BatchRenorm1d(n_in, warmup_steps=CROSSQ_WARMUP_UPDATES), mlp)
    return mlp


#: fixed input divisors per observation feature (all others 1): positions in units of 100 m, angles
#: that span [-pi, pi) in units of pi, the front wheel rate (5.7 .. 20 rad/s at 2 .. 7 m/s) in 10 rad/s,
#: the speed of ``rel`` (2 .. 7 m/s) in 10 m/s
FEATURE_DIVISORS = {"x_P": 100.0, "y_P": 100.0, "yaw": math.pi, "theta_R": math.pi, "theta_F": math.pi,
                    "theta_F_rate": 10.0, "speed": 10.0,
                    **{name: 0.1 for name in curvature_names()}}   # 1/m: a 10 m radius -> 1


class ObservationScale(nn.Module):
    """obs [..., n] -> obs * scale, a fixed per-feature scale (a buffer, saved and exported with the
    network). It brings features of very different magnitude to O(1): x_P and y_P reach hundreds of
    metres in a long ride and would otherwise dominate the first layer at initialisation."""

    def __init__(self, scale) -> None:
        super().__init__()
        self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32).reshape(-1))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return obs * self.scale


def observation_scale(settings: str, n_obs: int) -> list[float] | None:
    """Per-feature scale (1 / FEATURE_DIVISORS) for the observation of ``settings``; None when the
    settings are unknown or their layout has another length than ``n_obs``."""
    from whipple_rl.settings import feature_names

    try:
        names = feature_names(settings)
    except ValueError:
        return None
    if len(names) != int(n_obs):
        return None
    return [1.0 / FEATURE_DIVISORS.get(n, 1.0) for n in names]


def _actor_net(n_obs: int, hidden: tuple[int, ...], obs_scale=None) -> nn.Module:
    layers = [] if obs_scale is None else [ObservationScale(obs_scale)]
    return nn.Sequential(*layers, _mlp(n_obs, 2, hidden), NormalParamExtractor())


class ScaledQ(nn.Module):
    """Q(obs, action) = mlp([obs * scale, action])."""

    def __init__(self, n_obs: int, hidden: tuple[int, ...], obs_scale, layer_norm: bool = False,
                 batch_renorm: bool = False) -> None:
        super().__init__()
        self.scale = ObservationScale(obs_scale)
        self.mlp = _mlp(n_obs + 1, 1, hidden, layer_norm, batch_renorm)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([self.scale(obs), action], dim=-1))


class PolyakUpdate(SoftUpdate):
    """TorchRL's ``SoftUpdate(loss, tau=tau)`` (target <- target + tau (source - target) for each
    parameter of the loss's two Q networks, dimensionless ``tau``, e.g. 0.005) with a ``step`` that
    makes one in-place ``lerp_`` per parameter tensor. ``SoftUpdate.step`` walks its tensordicts on
    each call (about 0.23 ms per update on a 2-core AMD EPYC VM, 0.03 ms here), which matters once
    the rest of the update is compiled (``trainers.compiled_loss``). Buffers (the fixed observation
    scale) stay, as in ``SoftUpdate``."""

    def __init__(self, loss: SACLoss, tau: float) -> None:
        if not 0.0 < float(tau) <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {tau!r}")
        super().__init__(loss, tau=float(tau))
        source = loss.qvalue_network_params.flatten_keys()
        target = loss.target_qvalue_network_params.flatten_keys()
        self.pairs = [(target.get(key), source.get(key)) for key in source.keys()
                      if isinstance(source.get(key), nn.Parameter)]
        self.weight = 1.0 - self.eps   # as SoftUpdate

    @torch.no_grad()
    def step(self) -> None:
        """Move every target parameter a fraction ``tau`` towards its source, in place."""
        for target, source in self.pairs:
            target.lerp_(source, self.weight)


@dataclass
class SACParts:
    """The learner's parts: actor (stochastic, TorchRL), loss (incl. critics, targets, alpha),
    target updater (None for CrossQ, which has no target critics) and the three optimisers."""

    actor: ProbabilisticActor
    loss: SACLoss   # or CrossQLoss
    target_updater: SoftUpdate | None   # or its PolyakUpdate
    optim_actor: torch.optim.Optimizer
    optim_critic: torch.optim.Optimizer
    optim_alpha: torch.optim.Optimizer
    actor_net: nn.Module  # obs -> [loc, raw scale] (inside the actor)


def build_actor(n_obs: int, hidden: tuple[int, ...], limit: float = STEER_LIMIT,
                obs_scale=None) -> tuple[ProbabilisticActor, nn.Module]:
    """TanhNormal policy over the steering set angle in [-limit, limit] (rad); with ``obs_scale``
    the network starts with a fixed ``ObservationScale``."""
    net = _actor_net(n_obs, hidden, obs_scale)
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = Bounded(-limit, limit, shape=(1,), dtype=torch.float32)
    actor = ProbabilisticActor(module, in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                               distribution_kwargs={"low": -limit, "high": limit},
                               return_log_prob=False)
    return actor, net


def check_fast_update(preset: Preset, fast: bool) -> None:
    """``ValueError`` when the compiled update (``fast``, ``--compile``) is asked for with a CrossQ
    preset: the compiled update runs ``SACLoss``, CrossQ runs eagerly. ``build_sac`` checks it, and
    the trainer before it makes the run folder."""
    if fast and preset.crossq:
        raise ValueError("a CrossQ preset (--crossq) cannot use the compiled update (fast=True, --compile), "
                         "which compiles SACLoss: CrossQ runs eagerly; choose one")


def build_sac(n_obs: int, preset: Preset, limit: float = STEER_LIMIT, obs_scale=None,
              fast: bool = False) -> SACParts:
    """All SAC parts for observations of length ``n_obs`` and hyper-parameters ``preset``; with
    ``obs_scale`` (see ``observation_scale``) actor and critics scale their observation input.
    ``fast=True`` (the parts of the compiled update, ``trainers.compiled_loss``) makes the three Adam
    optimisers PyTorch's fused implementation (one kernel per step instead of a loop over the
    parameters) and the target update a ``PolyakUpdate`` instead of TorchRL's ``SoftUpdate``: the
    same Adam and the same soft update to float tolerance. ``preset.crossq``: TorchRL's ``CrossQLoss``
    with batch-renormalised critics, no target updater, Adam beta1 = 0.5 (``Preset``)."""
    check_fast_update(preset, fast)
    actor, net = build_actor(n_obs, preset.hidden, limit, obs_scale)
    norm, renorm = preset.critic_layer_norm, preset.crossq
    q_net = (_mlp(n_obs + 1, 1, preset.hidden, norm, renorm) if obs_scale is None
             else ScaledQ(n_obs, preset.hidden, obs_scale, norm, renorm))
    qvalue = ValueOperator(q_net, in_keys=["observation", "action"], out_keys=["state_action_value"])
    with torch.no_grad():  # materialise lazy shapes
        td = torch.zeros(2, n_obs)
        net(td)
    common = dict(num_qvalue_nets=2, loss_function="l2", alpha_init=preset.alpha_init, action_spec=actor.spec,
                  target_entropy="auto" if preset.target_entropy is None else float(preset.target_entropy))
    adam = {"lr": preset.lr, "fused": True} if fast else {"lr": preset.lr}
    if preset.crossq:
        loss, updater = CrossQLoss(actor, qvalue, **common), None   # no target critics to update
        adam["betas"] = (0.5, 0.999)
    else:
        loss = SACLoss(actor, qvalue, delay_qvalue=True, **common)
        updater = PolyakUpdate(loss, tau=preset.tau) if fast else SoftUpdate(loss, tau=preset.tau)
    loss.make_value_estimator(gamma=preset.gamma)
    optim_actor = torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), **adam)
    optim_critic = torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), **adam)
    optim_alpha = torch.optim.Adam([loss.log_alpha], **adam)
    return SACParts(actor, loss, updater, optim_actor, optim_critic, optim_alpha, net)


def sac_update(sac: SACParts, sample, on_nonfinite=None, update_actor: bool = True, loss_fn=None):
    """One SAC update on ``sample``: losses, one step of the three optimisers, soft target update.

    ``loss_fn`` computes the losses (default: ``sac.loss``, TorchRL's eager ``SACLoss``; the trainer
    passes a ``CompiledSACLoss`` of the same loss).

    ``on_nonfinite(out)`` is called (and should raise) when the total loss is not finite, before any
    parameter changes. With ``update_actor=False`` only the critics learn (actor and entropy
    coefficient are held: a critic warm-up for a trained actor). Returns the loss tensordict
    (loss_actor, loss_qvalue, loss_alpha, alpha, ...)."""
    out = (sac.loss if loss_fn is None else loss_fn)(sample)
    total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
    if on_nonfinite is not None and not torch.isfinite(total.detach()):
        on_nonfinite(out)
    if not update_actor:
        total = out["loss_qvalue"]
    optims = (sac.optim_actor, sac.optim_critic, sac.optim_alpha) if update_actor else (sac.optim_critic,)
    for o in optims:
        o.zero_grad(set_to_none=True)
    total.backward()
    for o in optims:
        o.step()
    if sac.target_updater is not None:
        sac.target_updater.step()
    return out


def steer_std_at_entropy(entropy: float) -> float:
    """Standard deviation (rad) of the steering set angle near zero steering for a TanhNormal policy
    of differential entropy ``entropy`` (nats, over the angle in rad): the Gaussian's
    exp(entropy) / sqrt(2 pi e), since limit * tanh(u) has slope ``limit`` at u = 0. Used to read a
    target entropy as exploration noise: -1 -> 5.1 deg, -2 -> 1.9 deg, -3 -> 0.69 deg."""
    return float(math.exp(entropy) / math.sqrt(2.0 * math.pi * math.e))


class DeterministicActor(nn.Module):
    """obs [..., n_obs] (float32) -> steering set angle [..., 1] (rad) = limit * tanh(loc)."""

    def __init__(self, net: nn.Module, limit: float = STEER_LIMIT) -> None:
        super().__init__()
        self.net = net
        self.limit = float(limit)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        loc, _scale = self.net(obs)
        return self.limit * torch.tanh(loc)


class SymmetrizedActor(nn.Module):
    """obs [B, n_obs] (float32) -> ``(actor(obs) - actor(obs * signs)) / 2`` [B, 1] (rad): the actor
    made exactly mirror-symmetric (``whipple_rl.evaluation.symmetry``); ``signs`` from
    ``whipple_rl.settings.mirror_signs``. One pass of the actor over the observations and their
    mirror images."""

    def __init__(self, actor: nn.Module, signs) -> None:
        super().__init__()
        self.actor = actor
        self.register_buffer("signs", torch.as_tensor(signs, dtype=torch.float32).reshape(-1))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        both = self.actor(torch.cat([obs, obs * self.signs], dim=0)).reshape(2, obs.shape[0], -1)
        return 0.5 * (both[0] - both[1])


def deterministic_actor(n_obs: int, hidden: tuple[int, ...], net_state: dict | None = None,
                        limit: float = STEER_LIMIT, obs_scale=None) -> DeterministicActor:
    """A fresh deterministic actor network (eval mode), optionally loaded from ``net_state`` (a
    state holding an ``ObservationScale``, key "0.scale", gets one)."""
    if obs_scale is None and net_state is not None and "0.scale" in net_state:
        obs_scale = net_state["0.scale"].tolist()
    net = _actor_net(n_obs, hidden, obs_scale)
    if net_state is not None:
        net.load_state_dict(net_state)
    return DeterministicActor(net, limit).eval().requires_grad_(False)
