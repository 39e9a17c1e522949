"""Checkpoints: atomic files, resume continues the counters, corrupt/mismatched checkpoints."""
import json
import math

import pytest
import torch

from whipple_rl.trainers.checkpoint import (CHECKPOINT_NAME, CheckpointError, load_checkpoint,
                                            load_deterministic_actor)
from whipple_rl.trainers.presets import PRESETS
from whipple_rl.trainers.standin import standin_config
from whipple_rl.trainers.trainer import train


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    res = train(standin_config(out, total_steps=1000, export=False))
    assert res.status == "done"
    return out


def test_run_files_and_summary(run_dir):
    for name in ("checkpoint.pt", "deployed.pt", "summary.json"):
        assert (run_dir / name).is_file()
    assert not [p for p in run_dir.iterdir() if ".tmp" in p.name]
    s = json.loads((run_dir / "summary.json").read_text())
    for key in ("steps", "curriculum_part", "curriculum_complete", "steps_to_curriculum_end", "wall_seconds",
                "env_steps_per_s", "updates_per_s", "validations"):
        assert key in s
    assert s["steps"] == 1000 and s["curriculum_part"] >= 1 and s["updates"] > 0
    assert list((run_dir / "logs").rglob("*.csv"))


def test_resume_continues_counters(run_dir, tmp_path):
    import shutil

    out = tmp_path / "r"
    shutil.copytree(run_dir, out)
    before = load_checkpoint(out)
    with pytest.warns(RuntimeWarning, match="empty replay buffer"):
        res = train(standin_config(out, total_steps=1500, resume=True, export=False))
    after = load_checkpoint(out)
    assert res.status == "done"
    assert before["counters"]["steps"] == 1000 and after["counters"]["steps"] == 1500
    assert after["counters"]["updates"] > before["counters"]["updates"]
    assert after["counters"]["wall_seconds"] > before["counters"]["wall_seconds"]
    w0 = before["loss"]["log_alpha"]
    assert not torch.equal(w0, after["loss"]["log_alpha"])  # learning went on from the old state


def test_resume_restores_state_exactly(run_dir, tmp_path):
    """Resuming to the same total steps changes nothing but the wall time."""
    import shutil

    out = tmp_path / "same"
    shutil.copytree(run_dir, out)
    before = load_checkpoint(out)
    train(standin_config(out, total_steps=1000, resume=True, export=False))
    after = load_checkpoint(out)
    for k in before["loss"]:
        assert torch.equal(before["loss"][k], after["loss"][k]), k
    assert before["curriculum"] == after["curriculum"] and before["schedule"] == after["schedule"]
    assert before["counters"]["updates"] == after["counters"]["updates"]


def test_existing_run_without_resume_is_refused(run_dir):
    data = (run_dir / CHECKPOINT_NAME).read_bytes()
    with pytest.raises(CheckpointError, match="--resume"):
        train(standin_config(run_dir, total_steps=1200, export=False))
    assert (run_dir / CHECKPOINT_NAME).read_bytes() == data


def test_mismatched_checkpoint_is_refused_and_kept(run_dir):
    data = (run_dir / CHECKPOINT_NAME).read_bytes()
    with pytest.raises(CheckpointError, match="settings 'prop'"):
        train(standin_config(run_dir, total_steps=1200, resume=True, settings="alt1", export=False))
    other = PRESETS["paper"].with_(workers=1, frames_per_batch=50)
    with pytest.raises(CheckpointError, match="preset"):
        train(standin_config(run_dir, total_steps=1200, resume=True, preset=other, export=False))
    assert (run_dir / CHECKPOINT_NAME).read_bytes() == data


def test_corrupt_checkpoint_clear_error_never_overwritten(tmp_path):
    out = tmp_path / "bad"
    out.mkdir()
    (out / CHECKPOINT_NAME).write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="not a readable"):
        train(standin_config(out, total_steps=500, resume=True, export=False))
    assert (out / CHECKPOINT_NAME).read_bytes() == b"not a checkpoint at all"
    with pytest.raises(CheckpointError, match="no checkpoint"):
        load_checkpoint(tmp_path / "missing")


def test_cli_reports_checkpoint_errors(tmp_path, capsys):
    from whipple_rl.cli import main

    out = tmp_path / "bad"
    out.mkdir()
    (out / CHECKPOINT_NAME).write_bytes(b"\x00" * 20)
    rc = main(["train", "--standin-env", "--total-steps", "100", "--out", str(out), "--resume", "--no-progress"])
    assert rc == 2
    assert "not a readable" in capsys.readouterr().err


def test_load_deterministic_actor(run_dir):
    module, meta = load_deterministic_actor(run_dir)
    for key in ("settings", "preset", "steps", "seed", "n_obs", "deployed_kind"):
        assert key in meta
    assert meta["settings"] == "prop" and meta["seed"] == 0 and meta["n_obs"] == 16
    obs = torch.randn(5, 16) * 10
    a = module(obs)
    assert a.shape == (5, 1) and a.dtype == torch.float32
    assert float(a.abs().max()) <= math.radians(70.0)
    assert module(obs[0]).shape == (1,)
    # same result from the checkpoint file (current actor) when nothing was validated
    m2, meta2 = load_deterministic_actor(run_dir / CHECKPOINT_NAME)
    if meta["deployed_kind"] == "last_unvalidated":
        torch.testing.assert_close(m2(obs), a)
    # deterministic: tanh of the loc, scaled
    loc, _ = module.net(obs)
    torch.testing.assert_close(a, math.radians(70.0) * torch.tanh(loc))


def test_resume_with_saved_buffer_keeps_the_transitions(tmp_path):
    """--save-buffer: the checkpoint holds the replay buffer, a resume starts from it (no warning),
    and the first logged buffer size after the resume counts the old transitions too."""
    import csv
    import warnings

    out = tmp_path / "buf"
    train(standin_config(out, total_steps=1000, save_buffer=True, export=False))
    assert (out / "buffer").is_dir()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        train(standin_config(out, total_steps=1500, resume=True, save_buffer=True, export=False))
    assert not [w for w in caught if "empty replay buffer" in str(w.message)]
    import shutil

    shutil.rmtree(out / "buffer")
    with pytest.warns(RuntimeWarning, match="buffer folder .* is missing"):
        train(standin_config(out, total_steps=1600, resume=True, save_buffer=True, export=False))
    rows = [(int(float(s)), float(v)) for s, v in csv.reader(open(next(out.rglob("buffer_size.csv"))))]
    first_after = min((r for r in rows if r[0] > 1000), key=lambda r: r[0])
    assert first_after[1] > 1000


def test_a_checkpoint_saved_before_newer_preset_fields_resumes_under_the_same_preset(tmp_path):
    """A preset saved without the fields added later (target_entropy, critic_layer_norm, n_step) matches
    the same preset with those fields at their defaults, and still differs where a value does."""
    fast = PRESETS["fast"].to_dict()
    old = {k: v for k, v in fast.items() if k not in ("target_entropy", "critic_layer_norm", "n_step")}
    path = tmp_path / CHECKPOINT_NAME
    torch.save({"format": "whipple-rl-checkpoint", "version": 1, "settings": "prop", "preset": old}, path)
    assert load_checkpoint(path, "prop", fast)["settings"] == "prop"
    with pytest.raises(CheckpointError, match="differs from 'fast' in n_step"):
        load_checkpoint(path, "prop", PRESETS["fast"].with_(n_step=3).to_dict())
