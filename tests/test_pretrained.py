"""The agents shipped in whipple_rl/assets: real files, their metadata, and a short ride.

``pretrained.pt`` is the default agent (``relcurv``, a residual agent: the LQR plus a learned
correction, scheduled on the speed); ``pretrained-prop.pt`` the agent of the paper's ``prop`` setting."""
import json

import numpy as np
import pytest

from whipple_rl.cli import main
from whipple_rl.explain import PRETRAINED_PATH, PRETRAINED_PROP_PATH, load_policy, read_policy_metadata
from whipple_rl.settings import feature_names, mirror_signs

SHIPPED = {"pretrained": PRETRAINED_PATH, "pretrained-prop": PRETRAINED_PROP_PATH}
SETTINGS = {"pretrained": "relcurv", "pretrained-prop": "prop"}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_agent_file_and_metadata(name):
    path = SHIPPED[name]
    assert path.is_file()
    assert path.stat().st_size <= 5 * 1024 * 1024
    meta = read_policy_metadata(path)
    assert meta["settings"] == SETTINGS[name]
    assert meta["command"].startswith(f"whipple-rl train --settings {SETTINGS[name]} --seed ")
    assert isinstance(meta["seed"], int) and meta["training_steps"] > 0
    assert meta["training_wall_seconds"] > 0 and meta["run_total_steps"] >= meta["training_steps"]
    assert meta["curriculum_complete"] is True and meta["deployed_kind"] == "curriculum_complete"
    assert meta["steps_to_curriculum_end"] <= meta["training_steps"]


def test_the_default_agent_is_the_lqr_plus_a_bounded_correction(plausible_observations):
    from whipple_rl.control import load_lqr

    meta = read_policy_metadata(PRETRAINED_PATH)
    assert meta["residual_prior"] == "lqr" and "--residual-lqr" in meta["command"]
    bound = meta["limit"]            # the correction's bound (rad)
    assert 0 < bound < np.radians(70)
    policy, lqr = load_policy("pretrained"), load_lqr("relcurv")
    obs = plausible_observations("relcurv", 64, seed=5)
    correction = policy(obs) - lqr(obs)
    inside = np.abs(lqr(obs)) < np.radians(70) - bound      # where the sum is not clipped
    assert np.all(np.abs(correction[inside]) <= bound + 1e-5)
    assert np.std(correction) > 1e-4                         # it learned something
    # the correction's authority is scheduled on the observed speed: min(1, v / 7 m/s)^P of the bound
    power = meta["residual_speed_power"]
    assert power == 2.0
    speed = obs[:, feature_names("relcurv").index("speed")]
    scale = np.clip(np.maximum(speed, 0.0) / 7.0, 0.0, 1.0) ** power
    assert scale.min() < 0.5
    assert np.all(np.abs(correction[inside]) <= scale[inside] * bound + 1e-5)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_pretrained_policy_steers_within_bounds(name):
    policy = load_policy(name)
    settings = SETTINGS[name]
    assert policy.settings == settings and list(policy.feature_names) == list(feature_names(settings))
    obs = np.random.default_rng(0).normal(size=(64, len(feature_names(settings)))).astype(np.float32)
    act = np.asarray(policy(obs))
    assert act.shape[0] == 64 and np.all(np.abs(act) <= np.radians(70) + 1e-6)
    assert np.std(act) > 1e-3        # not a constant


def test_demo_rides_the_shipped_agent(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--speeds", "4.5", "--duration", "10", "--out", str(out), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "no trained agent" not in text and "4.50" in text
    record = json.loads((out / "demo.json").read_text())
    assert record["policy"] == "pretrained" and len(record["results"]) == 1
    assert not record["results"][0]["failed"]


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_a_symmetrised_shipped_agent_is_mirror_symmetric(name):
    meta = read_policy_metadata(SHIPPED[name])
    if not meta.get("mirror_symmetrized"):
        pytest.skip(f"the shipped agent {name!r} is not symmetrised")
    policy = load_policy(name)
    settings = SETTINGS[name]
    obs = np.random.default_rng(1).normal(size=(64, len(feature_names(settings)))).astype(np.float32)
    signs = np.asarray(mirror_signs(settings), dtype=np.float32)
    np.testing.assert_allclose(policy(obs * signs), -policy(obs), atol=1e-6)
