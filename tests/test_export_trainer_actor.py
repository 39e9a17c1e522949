"""The trainer's deterministic actor: export (CLI and function) and load reproduce it to 1e-6."""
import json

import numpy as np
import pytest
import torch

from whipple_rl.cli import main
from whipple_rl.explain import load_policy, read_policy_metadata

ckpt = pytest.importorskip("whipple_rl.trainers.checkpoint")
agent = pytest.importorskip("whipple_rl.trainers.agent")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    torch.manual_seed(3)
    module = agent.deterministic_actor(16, (32, 32))
    state = {k: v + 0.3 * torch.randn_like(v) for k, v in module.net.state_dict().items()}
    rec = ckpt.deployed_record(state, n_obs=16, hidden=(32, 32), limit=float(np.radians(70)), settings="prop",
                               preset="tiny", steps=4321, seed=5, deployed_kind="last_unvalidated",
                               curriculum_complete=False, validation_error=None)
    d = tmp_path_factory.mktemp("run")
    ckpt.atomic_torch_save(rec, d / ckpt.DEPLOYED_NAME)
    return d


def _live(run_dir):
    module, _ = ckpt.load_deterministic_actor(run_dir)
    return module


def test_cli_export_matches_live_actor(run_dir, tmp_path, capsys):
    out = tmp_path / "policy.pt"
    assert main(["export", str(run_dir), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    meta = read_policy_metadata(out)
    assert meta["settings"] == "prop" and meta["training_steps"] == 4321 and meta["seed"] == 5
    assert meta["preset"] == "tiny" and meta["deployed_kind"] == "last_unvalidated"
    policy = load_policy(out)
    obs = np.random.default_rng(1).normal(scale=2.0, size=(200, 16)).astype(np.float32)
    with torch.no_grad():
        live = _live(run_dir)(torch.from_numpy(obs)).numpy()[:, 0]
    assert np.abs(live).max() > 0.05      # a non-trivial actor
    np.testing.assert_allclose(policy(obs), live, atol=1e-6, rtol=0)
    json.dumps(meta)


def test_run_folder_without_policy_file_uses_the_deployed_actor(run_dir):
    policy = load_policy(run_dir)
    obs = np.ones((4, 16), np.float32)
    with torch.no_grad():
        live = _live(run_dir)(torch.from_numpy(obs)).numpy()[:, 0]
    np.testing.assert_allclose(policy(obs), live, atol=1e-6)
    assert policy.settings == "prop"


def test_cli_export_bad_source(tmp_path, capsys):
    assert main(["export", str(tmp_path / "missing"), "--out", str(tmp_path / "p.pt")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["export", str(tmp_path / "empty"), "--out", str(tmp_path / "p.pt")]) == 2


def test_export_records_how_the_run_was_made(run_dir, tmp_path):
    (run_dir / "summary.json").write_text(json.dumps({
        "command": "whipple-rl train --settings prop --seed 5", "wall_seconds": 123.4, "steps": 5000,
        "steps_to_curriculum_end": 4000, "curriculum_complete": True}))
    try:
        out = tmp_path / "p.pt"
        assert main(["export", str(run_dir), "--out", str(out), "--meta", "note=shipped agent",
                     "--meta", "n=42", "--meta", "x=0.5", "--meta", "tag=nan"]) == 0
        meta = read_policy_metadata(out)
        assert meta["command"] == "whipple-rl train --settings prop --seed 5"
        assert meta["training_wall_seconds"] == pytest.approx(123.4)
        assert meta["training_steps"] == 4321 and meta["run_total_steps"] == 5000
        assert meta["steps_to_curriculum_end"] == 4000 and meta["note"] == "shipped agent"
        assert meta["n"] == 42 and meta["x"] == 0.5 and meta["tag"] == "nan"   # numbers stored as numbers
    finally:
        (run_dir / "summary.json").unlink()


def test_cli_export_bad_meta(run_dir, tmp_path, capsys):
    assert main(["export", str(run_dir), "--out", str(tmp_path / "p.pt"), "--meta", "no-equals"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_load_policy_takes_a_deployed_or_checkpoint_file(run_dir, tmp_path):
    policy = load_policy(run_dir / ckpt.DEPLOYED_NAME)
    obs = np.ones((3, 16), np.float32)
    with torch.no_grad():
        live = _live(run_dir)(torch.from_numpy(obs)).numpy()[:, 0]
    np.testing.assert_allclose(policy(obs), live, atol=1e-6)
    other = tmp_path / "other.pt"
    torch.save({"something": 1}, other)
    from whipple_rl.explain import PolicyFormatError
    with pytest.raises(PolicyFormatError):
        load_policy(other)
