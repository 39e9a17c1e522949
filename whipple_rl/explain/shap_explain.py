"""SHAP explanation of a policy (paper section 5.5, fig. 12).

Ride the benchmark path at 4 m/s with the policy, keep the observations made along the slalom,
and compute SHAP values of the steering set angle with shap's permutation explainer; the
features are ranked by their mean absolute SHAP value.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np


def shap_explanation(policy, observations: np.ndarray, background: np.ndarray | None = None,
                     feature_names: Sequence[str] | None = None, n_background: int = 100,
                     max_evals: int | str | None = None, seed: int = 0):
    """shap ``Explanation`` of ``policy`` (steering set angle, rad) on ``observations`` [n, n_obs].

    background: the masker's data (default: up to ``n_background`` rows drawn from ``observations``,
    seeded). max_evals: model evaluations per explained row for the permutation explainer (default:
    ``10 * (2 n_obs + 1)``, i.e. 10 permutations, forward and back).
    """
    import shap

    X = np.asarray(observations, dtype=np.float32)
    if X.ndim != 2 or X.shape[0] == 0:
        raise ValueError(f"observations must have shape [n >= 1, n_obs], got {X.shape}")
    names = list(feature_names if feature_names is not None else getattr(policy, "feature_names"))
    if len(names) != X.shape[1]:
        raise ValueError(f"{len(names)} feature names for observations with {X.shape[1]} entries")
    rng = np.random.default_rng(seed)
    if background is None:
        take = rng.choice(X.shape[0], size=min(n_background, X.shape[0]), replace=False)
        background = X[np.sort(take)]
    background = np.asarray(background, dtype=np.float32)
    if max_evals is None:
        max_evals = 10 * (2 * X.shape[1] + 1)

    def model(batch: np.ndarray) -> np.ndarray:
        return np.asarray(policy(np.asarray(batch, dtype=np.float32)), dtype=float).reshape(len(batch))

    masker = shap.maskers.Independent(background, max_samples=len(background))
    explainer = shap.PermutationExplainer(model, masker, feature_names=names, seed=seed)
    explanation = explainer(X, max_evals=max_evals, silent=True)
    explanation.feature_names = names
    return explanation


def shap_ranking(explanation) -> list[dict[str, Any]]:
    """``[{"feature", "mean_abs_shap"}, ...]`` sorted by mean |SHAP| (rad), largest first."""
    values = np.abs(np.asarray(explanation.values, dtype=float)).mean(axis=0)
    names = list(explanation.feature_names)
    order = np.argsort(-values, kind="stable")
    return [{"feature": names[i], "mean_abs_shap": float(values[i])} for i in order]


def benchmark_segment_range(name: str, path=None) -> tuple[float, float]:
    """Arc-length range (m) of a named segment of the benchmark path (``BENCHMARK_SEGMENTS``)."""
    from whipple_rl.paths import BENCHMARK_ELEMENTS, BENCHMARK_SEGMENTS, benchmark_path

    if name not in BENCHMARK_SEGMENTS:
        raise ValueError(f"unknown benchmark segment {name!r}; valid: {', '.join(BENCHMARK_SEGMENTS)}")
    path = path if path is not None else benchmark_path()
    if len(path.elements) != len(BENCHMARK_ELEMENTS):
        raise ValueError("the path is not the benchmark path")
    idx = BENCHMARK_SEGMENTS[name]
    lo = float(path.element_starts[idx[0]])
    hi = float(path.element_starts[idx[-1]] + path.elements[idx[-1]].arc_length)
    return lo, hi


def slalom_observations(result, path=None) -> tuple[np.ndarray, tuple[float, float]]:
    """Observations of a benchmark ride made while P_P0 is on the slalom; also the slalom's s-range (m)."""
    lo, hi = benchmark_segment_range("slalom", path if path is not None else result.path)
    s = np.asarray(result.s)
    keep = (s >= lo) & (s <= hi)
    if not keep.any():
        raise ValueError(f"the ride never reached the slalom (s in [{lo:.1f}, {hi:.1f}] m); "
                         f"it ended at s = {s[-1]:.1f} m ({result.failure_reason or 'not failed'})")
    return np.asarray(result.observation)[keep], (lo, hi)


def save_beeswarm(explanation, out: str | Path, max_display: int = 8, title: str | None = None) -> Path:
    """The beeswarm summary plot (features by mean |SHAP|, the rest grouped) as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import shap

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    plt.figure()
    shap.plots.beeswarm(explanation, max_display=max_display, show=False)
    fig = plt.gcf()
    if title:
        fig.axes[0].set_title(title)
    fig.axes[0].set_xlabel("SHAP value (impact on the steering set angle, rad)")
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out


def explain_policy(policy, speed: float = 4.0, out: str | Path | None = None, max_evals: int | None = None,
                   n_background: int = 100, seed: int = 0, settings: str | None = None, ride_result=None):
    """Ride the benchmark path at ``speed`` (m/s) through the slalom, explain the policy on its observations.

    ``ride_result``: explain the slalom observations of this benchmark ride instead of riding.

    Returns the shap ``Explanation`` (its ``.ranking`` attribute holds the JSON ranking list). With
    ``out`` (a folder) it writes ``shap_beeswarm.png`` and ``shap_ranking.json``
    (``{"ranking": [{"feature", "mean_abs_shap"}, ...], ...}``).
    """
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.evaluation.policies import load_policy
    from whipple_rl.paths import benchmark_path

    policy = load_policy(policy, settings=settings)
    if ride_result is None:   # ride to the end of the slalom only
        path = benchmark_path()
        _, slalom_end = benchmark_segment_range("slalom", path)
        ride_result = ride(policy, path, speed, settings=settings, path_name="benchmark", until_s=slalom_end + 1.0)
    X, (lo, hi) = slalom_observations(ride_result)
    explanation = shap_explanation(policy, X, feature_names=policy.feature_names, n_background=n_background,
                                   max_evals=max_evals, seed=seed)
    ranking = shap_ranking(explanation)
    explanation.ranking = ranking
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        save_beeswarm(explanation, out / "shap_beeswarm.png",
                      title=f"SHAP on the benchmark slalom at {speed:g} m/s")
        record = {"ranking": ranking, "speed": float(speed), "settings": policy.settings,
                  "policy": str(getattr(policy, "source", "") or policy), "n_observations": int(len(X)),
                  "slalom_s_range_m": [lo, hi], "ride_failed": ride_result.failed,
                  "ride_failure_reason": ride_result.failure_reason, "unit": "rad"}
        (out / "shap_ranking.json").write_text(json.dumps(record, indent=1))
    return explanation
