"""TorchRL's ``SACLoss`` forward pass compiled with ``torch.compile``.

The SAC update of this library is bound by per-operation overhead, not arithmetic: for the 2 x 128
networks and a batch of 256, the eager ``SACLoss`` forward runs several hundred small tensor and
tensordict operations. ``CompiledSACLoss`` runs the *same* loss module (the same parameters, the same
targets, the same random draws) as one compiled graph whose backward is compiled too, so that an
update calls a few fused kernels instead.

What it costs and buys (``whipple-rl bench --json``: ``sac_update_ms`` against ``sac_update_ms_eager``,
``sac_compile_s``): the first call compiles for tens of seconds to a few minutes on 2 cores (paid once
per process; the run's ``profile_seconds["compile"]`` shows it); after that an update takes about
two thirds of the eager time (11.2 against 16.6 ms in one bench run on a 2-core VM), and a whole
``fast`` run of 106 400 steps took 486 instead of 586 s (docs/training.md).

It draws the actor's reparameterised noise with PyTorch's own generator (``fallback_random``), so a
compiled update computes the eager update's losses and parameter changes to float tolerance from the
same state and seed (``tests/test_compiled_loss.py``).
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.objectives import SACLoss

from .nstep import STEPS_KEY

#: the entries of a replay-buffer sample that ``SACLoss`` reads (observation, action and the next step)
SAMPLE_KEYS = ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
               ("next", "terminated"))
#: the entries of ``SACLoss``'s output that the compiled loss returns
LOSS_KEYS = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")


class CompiledSACLoss:
    """``loss(sample) -> TensorDict`` with the entries ``LOSS_KEYS``, like ``SACLoss.forward``.

    loss: the ``SACLoss`` to run; its parameters, targets and entropy coefficient stay its own (the
        optimisers and the soft update keep working on ``loss`` as before; only the forward is compiled).
    compile: False runs the eager ``loss`` (same interface; for machines where compiling fails).

    Only the entries ``SAMPLE_KEYS`` of a sample are read, and ``"steps_to_next_obs"`` when it has one. The batch size must stay the same between
    calls (a new batch size compiles again). The first call and the first backward pass through its
    result compile (the trainer reports the first update's time as ``profile_seconds["compile"]``).
    """

    def __init__(self, loss: SACLoss, compile: bool = True) -> None:
        self.loss = loss
        self.compiled = bool(compile)
        self._forward = (torch.compile(self._losses, dynamic=False, options={"fallback_random": True})
                         if self.compiled else self._losses)

    def _losses(self, observation, action, next_observation, reward, done, terminated, steps=None):
        sample = TensorDict({"observation": observation, "action": action,
                             "next": {"observation": next_observation, "reward": reward, "done": done,
                                      "terminated": terminated}},
                            batch_size=observation.shape[:1])
        if steps is not None:   # n-step transitions (trainers.nstep): the target's discount is gamma^steps
            sample.set(STEPS_KEY, steps)
        out = self.loss(sample)
        return tuple(out[k] for k in LOSS_KEYS)

    def __call__(self, sample: TensorDictBase) -> TensorDict:
        values = self._forward(*(sample.get(k) for k in SAMPLE_KEYS), sample.get(STEPS_KEY, None))
        return TensorDict(dict(zip(LOSS_KEYS, values)), batch_size=[])
