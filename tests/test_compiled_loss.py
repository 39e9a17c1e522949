"""The trainer's fast SAC update (compiled SACLoss forward, fused Adam) against TorchRL's eager update."""
import pytest
import torch
from tensordict import TensorDict

from whipple_rl.trainers.agent import build_sac, sac_update
from whipple_rl.trainers.compiled_loss import LOSS_KEYS, CompiledSACLoss
from whipple_rl.trainers.presets import PRESETS

N_OBS, BATCH = 12, 64
PRESET = PRESETS["fast"].with_(hidden=(32, 32), batch_size=BATCH)


def _batch(seed: int) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    done = torch.rand(BATCH, 1, generator=g) < 0.1
    return TensorDict({"observation": torch.randn(BATCH, N_OBS, generator=g),
                       "action": torch.rand(BATCH, 1, generator=g) * 2 - 1,
                       "next": {"observation": torch.randn(BATCH, N_OBS, generator=g),
                                "reward": torch.rand(BATCH, 1, generator=g),
                                "done": done, "terminated": done.clone()}}, [BATCH])


def _parts(fused: bool):
    torch.manual_seed(0)
    return build_sac(N_OBS, PRESET, obs_scale=[0.5] * N_OBS, fused=fused)


def _params(sac) -> dict:
    return {k: v.detach().clone() for k, v in sac.loss.state_dict().items()}


@pytest.fixture(scope="module")
def runs():
    """Three updates from the same state and seed, eager (plain Adam) and fast (compiled, fused Adam)."""
    eager, fast = _parts(False), _parts(True)
    assert all(torch.equal(a, b) for a, b in zip(_params(eager).values(), _params(fast).values()))
    compiled = CompiledSACLoss(fast.loss)
    out = {"eager": [], "fast": []}
    for i in range(3):
        torch.manual_seed(100 + i)
        out["eager"].append(sac_update(eager, _batch(i)))
        torch.manual_seed(100 + i)
        out["fast"].append(sac_update(fast, _batch(i), loss_fn=compiled))
    return eager, fast, out


def test_fast_update_computes_the_eager_losses(runs):
    _, _, out = runs
    for e, f in zip(out["eager"], out["fast"]):
        for key in LOSS_KEYS:
            torch.testing.assert_close(f[key], e[key], rtol=1e-4, atol=1e-5, msg=key)


def test_fast_update_makes_the_eager_parameter_updates(runs):
    eager, fast, _ = runs
    pe, pf = _params(eager), _params(fast)
    assert pe.keys() == pf.keys()
    for key in pe:
        torch.testing.assert_close(pf[key], pe[key], rtol=1e-4, atol=1e-6, msg=key)
    # the updates moved the parameters (the comparison above is not between two untouched copies)
    fresh = _params(_parts(False))
    assert any(not torch.allclose(fresh[k], pe[k]) for k in pe)


def test_uncompiled_wrapper_is_the_eager_loss():
    sac = _parts(False)
    torch.manual_seed(5)
    direct = sac.loss(_batch(7))
    torch.manual_seed(5)
    wrapped = CompiledSACLoss(sac.loss, compile=False)(_batch(7))
    for key in LOSS_KEYS:
        torch.testing.assert_close(wrapped[key], direct[key], msg=key)


@pytest.mark.slow
def test_a_compiled_run_reports_its_compile_time(tmp_path):
    """``TrainConfig(compile_update=True)``: the run learns through the compiled loss and shows the
    first update (the compilation) in its profile."""
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import train

    preset = PRESETS["fast"].with_(hidden=(16, 16), batch_size=32, init_random_frames=200, workers=1,
                                   collector="parallel", frames_per_batch=100, buffer_size=10_000)
    res = train(standin_config(tmp_path, total_steps=600, preset=preset, compile_update=True))
    s = res.summary
    assert res.status == "done" and s["compile_update"] is True
    assert s["updates"] == pytest.approx((600 - 200) * 0.25, abs=30)
    assert 0 < s["profile_seconds"]["compile"] <= s["profile_seconds"]["updates"]
