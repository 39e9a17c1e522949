"""Validation of the deterministic actor (paper 4.3), and the choice of the fallback agent.

A validation rides up to ``rides`` rides of ``ride_steps`` control steps (30 s at 0.05 s) from
fresh random resets of the curriculum's current ranges and scores each ride by its error e_i
(``curriculum.ride_error``, from the per-step distance in m); it succeeds when every e_i <= eta_e.
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule

from .curriculum import ride_error, validation_success


def validation_errors(env, actor, rides: int, ride_steps: int, distance_key: str, eta_y: float,
                      eta_e: float, early_stop: bool = True) -> list[float]:
    """The errors e_i of up to ``rides`` rides of ``env`` with ``actor`` (float32 obs -> steering set
    angle, rad).

    ``distance_key``: the per-step distance (m) under ``("next", distance_key)``; a ride that ends
    terminated (a fall) scores 1. With ``early_stop`` the validation ends at the first ride with
    e_i > eta_e: the validation has failed then whatever the other rides give, so the decision is the
    paper's and an agent that is not there yet costs one or a few rides instead of ten."""
    policy = TensorDictModule(actor, in_keys=["observation"], out_keys=["action"])
    errors = []
    with torch.no_grad():
        for _ in range(rides):
            roll = env.rollout(ride_steps, policy=policy, break_when_any_done=True)
            failed = bool(roll["next", "terminated"].any())
            dist = roll["next", distance_key].reshape(-1).numpy()
            errors.append(ride_error(dist, failed, eta_y))
            if early_stop and not validation_success(errors[-1:], eta_e):
                break
    return errors


def better_fallback(part: int, mean_error: float, best: dict | None) -> bool:
    """Is a validation in ``part`` with ``mean_error`` (m) a better fallback agent than ``best`` (a
    deployed record with ``validation_part`` and ``validation_error``)? A later curriculum part
    (harder ranges) wins; within a part the lower mean error."""
    if best is None:
        return True
    best_part = int(best.get("validation_part", 1))
    if part != best_part:
        return part > best_part
    return mean_error <= float(best["validation_error"])
