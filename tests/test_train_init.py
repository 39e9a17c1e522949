"""Starting a training run from a trained actor: --init-actor, --start-part, --critic-warmup."""
import json

import pytest
import torch

from whipple_rl.trainers import checkpoint as ckpt
from whipple_rl.trainers.agent import STEER_LIMIT, deterministic_actor, observation_scale
from whipple_rl.trainers.standin import standin_config
from whipple_rl.trainers.trainer import train

HIDDEN = (16, 16)


def _record(tmp_path, hidden=HIDDEN, seed=3, name="deployed.pt"):
    """A deployed.pt of a random actor network (prop layout, 16 observations)."""
    torch.manual_seed(seed)
    det = deterministic_actor(16, hidden, obs_scale=observation_scale("prop", 16))
    state = {k: v.clone() for k, v in det.net.state_dict().items()}
    rec = ckpt.deployed_record(state, n_obs=16, hidden=hidden, limit=STEER_LIMIT, settings="prop",
                               preset="fast", steps=1234, seed=seed, deployed_kind="curriculum_complete",
                               curriculum_complete=True, validation_error=0.01)
    path = tmp_path / name
    ckpt.atomic_torch_save(rec, path)
    return path, state


def _same(a, b):
    return set(a) == set(b) and all(torch.equal(a[k], b[k]) for k in a)


def test_initial_actor_state_from_trainer_and_policy_files(tmp_path):
    from whipple_rl.explain.cli_export import export_run

    path, state = _record(tmp_path)
    got, info = ckpt.initial_actor_state(path)
    assert _same(got, state) and info["steps"] == 1234 and info["settings"] == "prop"
    got_dir, _ = ckpt.initial_actor_state(tmp_path)          # a run folder: its deployed.pt
    assert _same(got_dir, state)
    for symmetrize in (False, True):                          # exported, also the symmetrised file
        out, _ = export_run(str(path), out=str(tmp_path / f"policy-{symmetrize}.pt"), symmetrize=symmetrize)
        got_pol, info_pol = ckpt.initial_actor_state(out)
        assert _same(got_pol, state), symmetrize
        assert info_pol["n_obs"] == 16
    shipped, _ = ckpt.initial_actor_state("pretrained-prop")   # the shipped agents fit the fast preset
    fresh = deterministic_actor(16, (128, 128), obs_scale=observation_scale("prop", 16)).net.state_dict()
    assert {k: v.shape for k, v in shipped.items()} == {k: v.shape for k, v in fresh.items()}
    residual, info = ckpt.initial_actor_state("pretrained")    # the correction network of the residual agent
    fresh = deterministic_actor(17, (128, 128), obs_scale=observation_scale("relcurv", 17)).net.state_dict()
    assert {k: v.shape for k, v in residual.items()} == {k: v.shape for k, v in fresh.items()}
    assert info["residual_prior"] == "lqr" and info["settings"] == "relcurv"
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ckpt.CheckpointError, match="neither a trainer file"):
        ckpt.initial_actor_state(tmp_path / "notes.txt")
    with pytest.raises(ckpt.CheckpointError, match="no such file"):
        ckpt.initial_actor_state(tmp_path / "missing.pt")


def test_critic_warmup_holds_the_initial_actor_then_it_learns(tmp_path):
    path, state = _record(tmp_path)
    cfg = standin_config(tmp_path / "held", total_steps=800, init_actor=str(path), start_part=4,
                         critic_warmup=10_000, export=False)
    res = train(cfg)
    s = res.summary
    assert res.status == "done" and s["updates"] > 50
    assert s["start"] == {"init_actor": {"source": str(path), "steps": 1234, "seed": 3}, "start_part": 4}
    assert s["curriculum_part"] == 4 and all(v["part"] == 4 for v in s["validations"])
    ck = ckpt.load_checkpoint(tmp_path / "held")
    assert _same(ck["current_actor"]["net_state"], state)    # the actor was held for all updates
    assert ck["start"]["start_part"] == 4
    # the critics learned meanwhile: they differ from a fresh run's critics of the same seed
    fresh = train(standin_config(tmp_path / "fresh", total_steps=0, export=False))
    q_keys = [k for k in ck["loss"] if k.startswith("qvalue_network_params")]
    fresh_loss = ckpt.load_checkpoint(tmp_path / "fresh")["loss"]
    assert q_keys and any(not torch.equal(ck["loss"][k], fresh_loss[k]) for k in q_keys)
    assert fresh.summary["start"] == {"init_actor": None, "start_part": 1}
    # without the warm-up the actor moves from its initial weights
    train(standin_config(tmp_path / "moving", total_steps=800, init_actor=str(path), export=False))
    moved = ckpt.load_checkpoint(tmp_path / "moving")["current_actor"]["net_state"]
    assert not _same(moved, state)


def test_init_actor_that_does_not_fit_is_refused(tmp_path):
    path, _ = _record(tmp_path, hidden=(8, 8))
    with pytest.raises(ckpt.CheckpointError, match="does not fit the preset"):
        train(standin_config(tmp_path / "run", total_steps=200, init_actor=str(path), export=False))
    with pytest.raises(ValueError, match="start_part"):
        train(standin_config(tmp_path / "run2", total_steps=200, start_part=5, export=False))


def test_cli_fine_tune_flags(tmp_path):
    from whipple_rl.cli import main

    path, state = _record(tmp_path, hidden=(128, 128))
    out = tmp_path / "cli"
    args = ["train", "--standin-env", "--total-steps", "400", "--out", str(out), "--workers", "1",
            "--no-progress", "--init-actor", str(path), "--start-part", "4", "--critic-warmup", "100000",
            "--lr", "0.0001", "--alpha-init", "0.01", "--actor-lr", "2e-05"]
    assert main(args) == 0
    s = json.loads((out / "summary.json").read_text())
    assert "--init-actor" in s["command"] and "--lr 0.0001" in s["command"] and "--alpha-init 0.01" in s["command"]
    ck = ckpt.load_checkpoint(out)
    assert ck["preset"]["lr"] == 1e-4 and ck["preset"]["alpha_init"] == 0.01
    assert [g["lr"] for g in ck["optim_actor"]["param_groups"]] == [2e-5]
    assert [g["lr"] for g in ck["optim_critic"]["param_groups"]] == [1e-4]
    assert s["actor_lr"] == 2e-5 and "--actor-lr 2e-05" in s["command"]
    assert _same(ck["current_actor"]["net_state"], state)
    assert main(["train", "--standin-env", "--total-steps", "10", "--out", str(tmp_path / "x"),
                 "--lr", "0"]) == 2
