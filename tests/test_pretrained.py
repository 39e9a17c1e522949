"""The agent shipped in whipple_rl/assets/pretrained.pt: a real file, its metadata, and a short ride."""
import json

import numpy as np
import pytest

from whipple_rl.cli import main
from whipple_rl.explain import PRETRAINED_PATH, load_policy, read_policy_metadata
from whipple_rl.settings import feature_names


def test_shipped_agent_file_and_metadata():
    assert PRETRAINED_PATH.is_file()
    assert PRETRAINED_PATH.stat().st_size <= 5 * 1024 * 1024
    meta = read_policy_metadata(PRETRAINED_PATH)
    assert meta["settings"] == "prop"
    assert meta["command"].startswith("whipple-rl train --settings prop --seed ")
    assert isinstance(meta["seed"], int) and meta["training_steps"] > 0
    assert meta["training_wall_seconds"] > 0 and meta["run_total_steps"] >= meta["training_steps"]
    assert meta["curriculum_complete"] is True and meta["deployed_kind"] == "curriculum_complete"
    assert meta["steps_to_curriculum_end"] <= meta["training_steps"]


def test_pretrained_policy_steers_within_bounds():
    policy = load_policy("pretrained")
    assert policy.settings == "prop" and list(policy.feature_names) == list(feature_names("prop"))
    obs = np.random.default_rng(0).normal(size=(64, 16)).astype(np.float32)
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


def test_a_symmetrised_shipped_agent_is_mirror_symmetric():
    from whipple_rl.settings import mirror_signs

    meta = read_policy_metadata(PRETRAINED_PATH)
    if not meta.get("mirror_symmetrized"):
        pytest.skip("the shipped agent is not symmetrised")
    policy = load_policy("pretrained")
    obs = np.random.default_rng(1).normal(size=(64, 16)).astype(np.float32)
    signs = np.asarray(mirror_signs("prop"), dtype=np.float32)
    np.testing.assert_allclose(policy(obs * signs), -policy(obs), atol=1e-6)
