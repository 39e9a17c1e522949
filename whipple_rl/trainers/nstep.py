"""n-step transitions for the replay buffer: the discounted reward of up to n steps and the observation
n steps on, so that SAC's target bootstraps from further ahead.

A collected batch holds whole stretches of trajectories in time order (``("collector", "traj_ids")``
names each step's trajectory; a trajectory's last step is its done step). For each step t,
``n_step_transitions`` looks ahead over the m <= n steps t, t+1, ..., t+m-1 of the same trajectory
inside the batch (fewer than n where the trajectory ends or the batch does) and writes

- ``("next", "reward")`` = sum_k gamma^k r_{t+k} (k < m),
- every other ``"next"`` entry (observation, done, terminated, ...) of step t+m-1,
- ``"steps_to_next_obs"`` = m (int64, shape (1,)),

which TorchRL's TD(0) value estimator (the one ``SACLoss`` uses) reads as the discount gamma^m of
the bootstrapped value: target = R_t + gamma^m (1 - terminated) V(s_{t+m}). Observation and action
stay those of step t. The returns are not corrected for the policy having changed since the data was
collected (as in DrQ-v2 or TD3 with n-step returns); n = 1 gives back the batch's own transitions.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

#: the key holding m, the number of steps a transition spans (TorchRL's value estimators' default)
STEPS_KEY = "steps_to_next_obs"
TRAJ_KEY = ("collector", "traj_ids")


def n_step_transitions(batch: TensorDictBase, n: int, gamma: float) -> TensorDictBase:
    """n-step transitions of ``batch`` (shape [T], time order within each trajectory; see the module
    docstring). Returns a new tensordict of the same shape and keys plus ``"steps_to_next_obs"``."""
    if int(n) != n or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
    if batch.batch_dims != 1:
        raise ValueError(f"batch must be flat (shape [T]), got batch size {tuple(batch.batch_size)}")
    n = int(n)
    T = batch.shape[0]
    traj = batch.get(TRAJ_KEY).reshape(T)
    reward = batch.get(("next", "reward"))
    ret = reward.clone()
    steps = torch.arange(T)
    last = steps.clone()                         # index of the last step each transition spans
    open_ = torch.ones(T, dtype=torch.bool)      # the look-ahead of t may still extend
    for k in range(1, n):
        ahead = steps + k
        inside = ahead < T
        same = torch.zeros(T, dtype=torch.bool)
        same[inside] = traj[ahead[inside]] == traj[inside]
        open_ = open_ & same
        idx = torch.where(open_, ahead, last)   # open_ is False wherever ahead >= T
        ret = ret + torch.where(open_.view(-1, *([1] * (reward.dim() - 1))), gamma ** k * reward[idx], 0.0)
        last = idx
    out = batch.clone()
    nxt = batch.get("next")
    out.set("next", nxt[last])                   # next observation, done flags, ... of step t+m-1
    out.set(("next", "reward"), ret)
    out.set(STEPS_KEY, (last - steps + 1).view(T, 1))
    return out
