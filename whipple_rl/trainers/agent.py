"""SAC networks with TorchRL parts: TanhNormal actor, twin Q critics (SACLoss makes the targets and
tunes the entropy coefficient), and the deterministic actor used for validation and deployment."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from .presets import Preset

#: steering set angle bound (rad), = whipple_rl.bicycle.STEER_SET_LIMIT
STEER_LIMIT = math.radians(70.0)


def _mlp(n_in: int, n_out: int, hidden: tuple[int, ...]) -> MLP:
    return MLP(in_features=n_in, out_features=n_out, num_cells=list(hidden), activation_class=nn.ReLU)


@dataclass
class SACParts:
    """The learner's parts: actor (stochastic, TorchRL), loss (incl. critics, targets, alpha),
    target updater and the three optimisers."""

    actor: ProbabilisticActor
    loss: SACLoss
    target_updater: SoftUpdate
    optim_actor: torch.optim.Optimizer
    optim_critic: torch.optim.Optimizer
    optim_alpha: torch.optim.Optimizer
    actor_net: nn.Module  # obs -> [loc, raw scale] (inside the actor)


def build_actor(n_obs: int, hidden: tuple[int, ...], limit: float = STEER_LIMIT) -> tuple[ProbabilisticActor, nn.Module]:
    """TanhNormal policy over the steering set angle in [-limit, limit] (rad)."""
    net = nn.Sequential(_mlp(n_obs, 2, hidden), NormalParamExtractor())
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = Bounded(-limit, limit, shape=(1,), dtype=torch.float32)
    actor = ProbabilisticActor(module, in_keys=["loc", "scale"], spec=spec, distribution_class=TanhNormal,
                               distribution_kwargs={"low": -limit, "high": limit},
                               return_log_prob=False)
    return actor, net


def build_sac(n_obs: int, preset: Preset, limit: float = STEER_LIMIT) -> SACParts:
    """All SAC parts for observations of length ``n_obs`` and hyper-parameters ``preset``."""
    actor, net = build_actor(n_obs, preset.hidden, limit)
    q_net = _mlp(n_obs + 1, 1, preset.hidden)
    qvalue = ValueOperator(q_net, in_keys=["observation", "action"], out_keys=["state_action_value"])
    with torch.no_grad():  # materialise lazy shapes
        td = torch.zeros(2, n_obs)
        net(td)
    loss = SACLoss(actor, qvalue, num_qvalue_nets=2, loss_function="l2", alpha_init=preset.alpha_init,
                   action_spec=actor.spec, target_entropy="auto", delay_qvalue=True)
    loss.make_value_estimator(gamma=preset.gamma)
    updater = SoftUpdate(loss, tau=preset.tau)
    optim_actor = torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=preset.lr)
    optim_critic = torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), lr=preset.lr)
    optim_alpha = torch.optim.Adam([loss.log_alpha], lr=preset.lr)
    return SACParts(actor, loss, updater, optim_actor, optim_critic, optim_alpha, net)


class DeterministicActor(nn.Module):
    """obs [..., n_obs] (float32) -> steering set angle [..., 1] (rad) = limit * tanh(loc)."""

    def __init__(self, net: nn.Module, limit: float = STEER_LIMIT) -> None:
        super().__init__()
        self.net = net
        self.limit = float(limit)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        loc, _scale = self.net(obs)
        return self.limit * torch.tanh(loc)


def deterministic_actor(n_obs: int, hidden: tuple[int, ...], net_state: dict | None = None,
                        limit: float = STEER_LIMIT) -> DeterministicActor:
    """A fresh deterministic actor network (eval mode), optionally loaded from ``net_state``."""
    net = nn.Sequential(_mlp(n_obs, 2, hidden), NormalParamExtractor())
    if net_state is not None:
        net.load_state_dict(net_state)
    return DeterministicActor(net, limit).eval().requires_grad_(False)
