"""Mirror augmentation of transitions for the replay buffer.

The Whipple bicycle is symmetric about its x-z plane, so every ride has a mirror image (y -> -y) that is
a ride of the same bicycle on the mirrored path with the negated steering set angle; reward and done
are the same. Adding each collected transition together with its mirror image doubles the data at no
simulation cost and pushes the policy towards the symmetry (steer 0 on a straight with no offset).
"""
from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase

OBSERVATION_KEYS = ("observation", ("next", "observation"))


def mirror_transitions(batch: TensorDictBase, signs: Sequence[float] | torch.Tensor) -> TensorDictBase:
    """The mirror images of ``batch`` (observations times ``signs``, action negated; the rest copied).

    signs: one +-1 per observation entry (``whipple_rl.settings.mirror_signs``).
    """
    signs = torch.as_tensor(signs, dtype=batch["observation"].dtype)
    n_obs = batch["observation"].shape[-1]
    if signs.shape != (n_obs,):
        raise ValueError(f"signs must have one entry per observation entry ({n_obs}), got shape {tuple(signs.shape)}")
    out = batch.clone()
    for key in OBSERVATION_KEYS:
        out.set(key, batch.get(key) * signs)
    out.set("action", -batch.get("action"))
    return out
