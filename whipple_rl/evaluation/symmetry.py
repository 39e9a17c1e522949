"""Mirror-symmetrised policies.

The bicycle is symmetric about its x-z plane: the mirror image (y -> -y) of a ride is a ride of the same
bicycle on the mirrored path with the negated steering set angle (``whipple_rl.settings.mirror_signs``).
A trained network is only approximately symmetric; its symmetrised version

    a_sym(obs) = (a(obs) - a(mirror(obs))) / 2

is exactly symmetric: it steers straight (0 rad) when riding on a straight path without offset, roll or
rates, and it treats left and right turns alike. Two forms:

- ``SymmetrizedActor``: a torch module around an actor (float32 ``[B, n_obs]`` -> ``[B, 1]``), for
  ``export_policy`` (``whipple-rl export --symmetrize``): the file then holds the symmetric policy.
- ``MirrorSymmetricPolicy``: a wrapper of any policy object (policy contract, docs/dev/contracts.md).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from whipple_rl.settings import mirror_signs_for


def SymmetrizedActor(actor, signs):  # noqa: N802 - the class, imported late (torch is heavy)
    """A torch module: ``(actor(obs) - actor(obs * signs)) / 2`` for float32 obs ``[B, n_obs]`` ->
    ``[B, 1]`` (steering set angle, rad); ``signs`` from ``whipple_rl.settings.mirror_signs``
    (``whipple_rl.trainers.agent.SymmetrizedActor``)."""
    from whipple_rl.trainers.agent import SymmetrizedActor as symmetrized

    return symmetrized(actor, signs)


class MirrorSymmetricPolicy:
    """Any policy made mirror-symmetric: ``(p(obs) - p(obs * signs)) / 2`` (steering set angle, rad).

    Keeps ``settings``, ``feature_names`` and ``metadata`` of the wrapped policy; pickles when the
    wrapped policy does (a policy loaded from a file does).
    """

    def __init__(self, policy: Any):
        for attr in ("settings", "feature_names"):
            if not hasattr(policy, attr):
                raise TypeError(f"policy must have .{attr} (the policy contract), got {type(policy).__name__}")
        if isinstance(policy, MirrorSymmetricPolicy):
            policy = policy.policy
        self.policy = policy
        self.settings = policy.settings
        self.feature_names = list(policy.feature_names)
        self.signs = np.asarray(mirror_signs_for(self.feature_names), dtype=np.float32)
        self.metadata = dict(getattr(policy, "metadata", {}) or {}, mirror_symmetrized=True)
        self.source = getattr(policy, "source", "")

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim == 0 or obs.shape[-1] != len(self.signs):
            raise ValueError(f"observation must have shape [..., {len(self.signs)}], got shape {obs.shape}")
        both = np.asarray(self.policy(np.stack([obs, obs * self.signs])), dtype=np.float64)   # one call
        return 0.5 * (both[0] - both[1])

    def __repr__(self) -> str:
        return f"MirrorSymmetricPolicy({self.policy!r})"
