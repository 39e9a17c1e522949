"""SHAP on hand-made policies: the ranking recovers a linear policy's weight order."""
import json

import numpy as np
import pytest

from whipple_rl.explain.shap_explain import save_beeswarm, shap_explanation, shap_ranking


class LinearPolicy:
    def __init__(self, weights, names):
        self.w = np.asarray(weights, dtype=float)
        self.feature_names = list(names)
        self.settings = "prop"

    def __call__(self, obs):
        return np.asarray(obs, dtype=float) @ self.w


def test_ranking_recovers_linear_weights(tmp_path):
    rng = np.random.default_rng(1)
    n_obs = 8
    weights = rng.permutation(np.array([4.0, -3.0, 2.0, -1.5, 1.0, 0.5, -0.25, 0.0]))
    names = [f"f{i}" for i in range(n_obs)]
    policy = LinearPolicy(weights, names)
    X = rng.normal(size=(120, n_obs)).astype(np.float32)
    explanation = shap_explanation(policy, X, n_background=60, seed=0)
    assert explanation.values.shape == (120, n_obs)
    # additivity: base value + sum of SHAP values = prediction
    np.testing.assert_allclose(explanation.base_values + explanation.values.sum(1), policy(X), atol=1e-4)
    ranking = shap_ranking(explanation)
    expected = [names[i] for i in np.argsort(-np.abs(weights), kind="stable")]
    assert [r["feature"] for r in ranking] == expected
    assert all(a["mean_abs_shap"] >= b["mean_abs_shap"] for a, b in zip(ranking, ranking[1:]))
    # for a linear model the mean |SHAP| is |w| * mean |x - mean(background)|
    top = ranking[0]
    i = names.index(top["feature"])
    assert top["mean_abs_shap"] == pytest.approx(abs(weights[i]) * np.abs(X[:, i] - X[:, i].mean()).mean(), rel=0.15)
    json.dumps({"ranking": ranking})
    png = save_beeswarm(explanation, tmp_path / "bee.png")
    assert png.stat().st_size > 1000


def test_bad_shapes():
    policy = LinearPolicy(np.ones(3), ["a", "b", "c"])
    with pytest.raises(ValueError, match="shape"):
        shap_explanation(policy, np.zeros(3))
    with pytest.raises(ValueError, match="feature names"):
        shap_explanation(policy, np.zeros((4, 3)), feature_names=["a"])
