"""n-step transitions (trainers.nstep): returns, bootstrap observation and discount, and the trainer."""
import pytest
import torch
from tensordict import TensorDict

from whipple_rl.trainers.agent import build_sac
from whipple_rl.trainers.bench import random_batches
from whipple_rl.trainers.compiled_loss import CompiledSACLoss
from whipple_rl.trainers.nstep import STEPS_KEY, n_step_transitions
from whipple_rl.trainers.presets import PRESETS, Preset


def _batch():
    """Two trajectories in one batch: steps 0-3 (terminated at 3), steps 4-6 (cut by the batch end)."""
    T = 7
    t = torch.arange(T)
    return TensorDict({"observation": t.float().view(T, 1), "action": torch.zeros(T, 1),
                       "next": {"observation": (t + 1).float().view(T, 1), "reward": (t + 1).float().view(T, 1),
                                "done": (t == 3).view(T, 1), "terminated": (t == 3).view(T, 1)},
                       "collector": {"traj_ids": torch.tensor([0, 0, 0, 0, 1, 1, 1])}}, [T])


def test_returns_bootstrap_observation_and_steps():
    out = n_step_transitions(_batch(), 3, 0.5)
    assert out["next", "reward"].view(-1).tolist() == [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3 + 0.25 * 4, 3 + 0.5 * 4, 4,
                                                       5 + 0.5 * 6 + 0.25 * 7, 6 + 0.5 * 7, 7]
    assert out["next", "observation"].view(-1).tolist() == [3, 4, 4, 4, 7, 7, 7]
    assert out[STEPS_KEY].view(-1).tolist() == [3, 3, 2, 1, 3, 2, 1]
    assert out["next", "terminated"].view(-1).tolist() == [False, True, True, True, False, False, False]
    assert torch.equal(out["observation"], _batch()["observation"]) and torch.equal(out["action"], _batch()["action"])


def test_one_step_is_the_batch_itself():
    b = _batch()
    out = n_step_transitions(b, 1, 0.99)
    assert (out[STEPS_KEY] == 1).all()
    for key in (("next", "reward"), ("next", "observation"), ("next", "terminated")):
        assert torch.equal(out[key], b[key])


def test_bad_input():
    b = _batch()
    for n in (0, 2.5):
        with pytest.raises(ValueError, match="n must be"):
            n_step_transitions(b, n, 0.9)
    with pytest.raises(ValueError, match="gamma"):
        n_step_transitions(b, 2, 1.5)
    with pytest.raises(ValueError, match="flat"):
        n_step_transitions(b.reshape(1, 7), 2, 0.9)
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="n_step"):
            Preset("x", n_step=bad)
    d = PRESETS["fast"].to_dict()
    del d["n_step"]  # a run saved before the field existed
    assert Preset.from_dict(d).n_step == 1


def test_sac_target_discounts_by_gamma_to_the_steps():
    """The contract n-step relies on: SACLoss's TD(0) estimator reads "steps_to_next_obs" as gamma^m."""
    sac = build_sac(16, PRESETS["fast"].with_(hidden=(16, 16)))
    est = sac.loss.value_estimator
    g = float(est.gamma)
    td = TensorDict({"next": {"reward": torch.tensor([[1.0], [1.0], [1.0]]),
                              "done": torch.tensor([[False], [False], [True]]),
                              "terminated": torch.tensor([[False], [False], [True]]),
                              est.tensor_keys.value: torch.tensor([[10.0], [10.0], [10.0]])},
                     STEPS_KEY: torch.tensor([[1], [3], [2]])}, [3])
    target = est.value_estimate(td).view(-1)
    assert target.tolist() == pytest.approx([1 + g * 10, 1 + g ** 3 * 10, 1.0])


def test_losses_use_the_steps_eager_and_through_the_wrapper():
    b = random_batches(1, 64)[0]
    torch.manual_seed(0)
    sac = build_sac(16, PRESETS["fast"].with_(hidden=(16, 16)), obs_scale=[1.0] * 16)
    wrapper = CompiledSACLoss(sac.loss, compile=False)
    torch.manual_seed(1)
    one = sac.loss(b)["loss_qvalue"]
    b3 = b.clone()
    b3.set(STEPS_KEY, torch.full((64, 1), 3))
    torch.manual_seed(1)
    three = sac.loss(b3)["loss_qvalue"]
    torch.manual_seed(1)
    three_wrapped = wrapper(b3)["loss_qvalue"]
    assert not torch.allclose(one, three)
    assert torch.allclose(three, three_wrapped)


def test_trainer_with_n_step_stores_n_step_transitions(tmp_path):
    from whipple_rl.cli import main
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import Trainer

    # (a run with --n-step: tests/test_train.py::test_cli_preset_overrides)
    assert main(["train", "--standin-env", "--total-steps", "10", "--out", str(tmp_path / "bad"),
                 "--n-step", "0"]) == 2
    cfg = standin_config(tmp_path / "tr", total_steps=0, preset=PRESETS["fast"].with_(
        hidden=(16, 16), batch_size=32, init_random_frames=0, workers=1, collector="parallel",
        frames_per_batch=100, buffer_size=1000, n_step=3))
    tr = Trainer(cfg)
    tr._setup()
    try:
        batch = _batch()   # with observations of the stand-in env's length
        batch.set("observation", torch.zeros(7, tr.n_obs))
        batch.set(("next", "observation"), torch.zeros(7, tr.n_obs))
        tr._store(batch)
        stored = tr.rb.storage[:7]
        assert stored[STEPS_KEY].view(-1).tolist() == [3, 3, 2, 1, 3, 2, 1]
        assert stored["next", "reward"].view(-1)[0] == pytest.approx(1 + 0.99 * 2 + 0.99 ** 2 * 3)
    finally:
        tr.val_env.close()
