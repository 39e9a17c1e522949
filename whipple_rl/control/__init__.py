"""Classical control baselines with the policy interface (docs/dev/contracts.md).

``load_lqr(settings="prop")`` -> a gain-scheduled LQR path follower (:class:`LQRController`):
``policy(obs[..., n_obs]) -> delta_set[...]`` (rad), ``.settings``, ``.feature_names``.
The design models are cached in ``lqr_models.npz`` (regenerate: ``python -m whipple_rl.control.linearize``).
Importing this package needs numpy and scipy only (no Exudyn, no torch).
"""
from whipple_rl.control.lqr import (EVALUATION_SPEEDS, STEER_SET_LIMIT, GainSchedule, LQRController,
                                    LQRWeights, ObservationLayout, PreviewUse, dlqr, estimate_path,
                                    load_lqr, steady_turn)
from whipple_rl.control.models import (DEFAULT_MODELS_PATH, STATE_NAMES, LinearModels, benchmark_model)

#: names accepted by :func:`load_baseline`
BASELINES = ("lqr",)


def load_baseline(name: str = "lqr", settings: str = "prop", **kwargs):
    """A classical baseline policy by name (``"lqr"``); used by ``whipple_rl.explain.load_policy``."""
    if name != "lqr":
        raise ValueError(f"unknown baseline {name!r}; valid baselines: {', '.join(BASELINES)}")
    return load_lqr(settings=settings, **kwargs)


__all__ = ["BASELINES", "DEFAULT_MODELS_PATH", "EVALUATION_SPEEDS", "STATE_NAMES", "STEER_SET_LIMIT",
           "GainSchedule", "LQRController", "LQRWeights", "LinearModels", "ObservationLayout", "PreviewUse",
           "benchmark_model", "dlqr", "estimate_path", "load_baseline", "load_lqr", "steady_turn"]
