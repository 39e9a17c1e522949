"""The trainer's fast SAC update (compiled SACLoss forward, fused Adam) against TorchRL's eager update."""
import pytest
import torch
from tensordict import TensorDict

from torchrl.objectives import SoftUpdate

from whipple_rl.trainers.agent import PolyakUpdate, build_sac, sac_update
from whipple_rl.trainers.compiled_loss import LOSS_KEYS, CompiledSACLoss
from whipple_rl.trainers.presets import PRESETS

N_OBS, BATCH = 12, 64
PRESET = PRESETS["fast"].with_(hidden=(32, 32), batch_size=BATCH)


@pytest.fixture(autouse=True)
def fresh_compile_cache():
    """Each CompiledSACLoss compiles a graph of its own, and PyTorch compiles at most 8 of one
    function per process (later ones run eagerly): each test starts without the others' graphs."""
    torch.compiler.reset()
    yield


def _batch(seed: int) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    done = torch.rand(BATCH, 1, generator=g) < 0.1
    return TensorDict({"observation": torch.randn(BATCH, N_OBS, generator=g),
                       "action": torch.rand(BATCH, 1, generator=g) * 2 - 1,
                       "next": {"observation": torch.randn(BATCH, N_OBS, generator=g),
                                "reward": torch.rand(BATCH, 1, generator=g),
                                "done": done, "terminated": done.clone()}}, [BATCH])


def _parts(fast: bool, preset=PRESET):
    torch.manual_seed(0)
    return build_sac(N_OBS, preset, obs_scale=[0.5] * N_OBS, fast=fast)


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


@pytest.mark.parametrize("layer_norm", [False, True])
def test_fast_updates_draw_the_eager_random_numbers(layer_norm):
    """Updates one after the other from one seed, with no reseeding between them (as in training,
    where the replay buffer draws its samples from the same generator): the compiled updates draw
    exactly the eager ones' random numbers, so the generator ends in the same state and every
    update's losses match. Fails if the compiled backward draws noise of its own."""
    preset = PRESET.with_(critic_layer_norm=layer_norm)
    eager, fast = _parts(False, preset), _parts(True, preset)
    compiled = CompiledSACLoss(fast.loss)
    for sac, loss_fn in ((fast, compiled), (eager, None)):   # compile first, from the same state
        torch.manual_seed(20)
        sac_update(sac, _batch(0), loss_fn=loss_fn)
    states, losses = {}, {"eager": [], "fast": []}
    for name, sac, loss_fn in (("eager", eager, None), ("fast", fast, compiled)):
        torch.manual_seed(21)
        for i in range(1, 4):
            losses[name].append(sac_update(sac, _batch(i), loss_fn=loss_fn)["loss_actor"].detach())
        states[name] = torch.get_rng_state()
    assert torch.equal(states["fast"], states["eager"])
    torch.testing.assert_close(losses["fast"], losses["eager"], rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("layer_norm", [False, True])
def test_fast_backward_gives_every_eager_gradient(layer_norm):
    """One backward pass through the compiled loss: the gradient of every parameter (actor, both Q
    networks, entropy coefficient) is the eager one, with plain and with LayerNorm critics (the
    compile options change which forward values the backward reads)."""
    preset = PRESET.with_(critic_layer_norm=layer_norm)
    grads = {}
    for name, sac, loss_fn in (("eager", eager := _parts(False, preset), eager.loss),
                               ("fast", fast := _parts(True, preset), CompiledSACLoss(fast.loss))):
        torch.manual_seed(3)
        out = loss_fn(_batch(11))
        (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
        grads[name] = {k: p.grad for k, p in sac.loss.named_parameters()}
    assert grads["eager"].keys() == grads["fast"].keys()
    for key, g in grads["eager"].items():
        assert g is not None and grads["fast"][key] is not None, key
        torch.testing.assert_close(grads["fast"][key], g, rtol=1e-4, atol=1e-6, msg=key)


@pytest.mark.parametrize("other", [dict(hidden=(8, 8)), dict(critic_layer_norm=True), dict(gamma=0.9)])
def test_two_compiled_losses_in_one_process_each_run_their_own(other):
    """A second ``CompiledSACLoss`` in the same process, with networks of other shapes, other layers,
    or the same networks and another discount, compiles its own graph (the compiled graph does not
    check the loss module's attributes) and computes its own losses."""
    for preset in (PRESET.with_(hidden=(24, 24)), PRESET.with_(**{"hidden": (24, 24), **other})):
        sac = _parts(True, preset)
        torch.manual_seed(4)
        fast = CompiledSACLoss(sac.loss)(_batch(5))
        torch.manual_seed(4)
        eager = sac.loss(_batch(5))
        for key in LOSS_KEYS:
            torch.testing.assert_close(fast[key], eager[key], rtol=1e-4, atol=1e-5, msg=(preset, key))


def test_compiled_calls_leave_the_loss_module_as_eager_calls_do():
    """The compiled graph does not check the loss module's attributes, so it must not change them:
    after compiled updates (a state dict read between them, as a checkpoint does) the module's
    attributes, buffers and state-dict keys are those after eager updates."""
    def layout(sac):
        loss = sac.loss
        return sorted(vars(loss)), sorted(dict(loss.named_buffers())), sorted(loss.state_dict())

    eager, fast = _parts(False), _parts(True)
    compiled = CompiledSACLoss(fast.loss)
    for i in range(3):
        sac_update(eager, _batch(i))
        sac_update(fast, _batch(i), loss_fn=compiled)
        assert layout(fast) == layout(eager), i


def test_polyak_update_moves_the_targets_as_softupdate():
    """``PolyakUpdate`` (the fast parts' target update) moves the loss's own target parameters as
    TorchRL's ``SoftUpdate`` does; a tau outside (0, 1] is refused."""
    a, b = _parts(False), _parts(True)
    assert isinstance(a.target_updater, SoftUpdate) and isinstance(b.target_updater, PolyakUpdate)
    for sac in (a, b):   # move the sources away from the targets
        with torch.no_grad():
            for p in sac.loss.qvalue_network_params.flatten_keys().values():
                p.add_(0.1)
    before = {k: v.clone() for k, v in b.loss.target_qvalue_network_params.flatten_keys().items()}
    a.target_updater.step()
    b.target_updater.step()
    ta = a.loss.target_qvalue_network_params.flatten_keys()
    tb = b.loss.target_qvalue_network_params.flatten_keys()
    moved = {k for k, v in b.loss.qvalue_network_params.flatten_keys().items() if isinstance(v, torch.nn.Parameter)}
    assert moved and moved != set(before)   # the fixed observation scale is a buffer
    for key in before:   # parameters move, buffers stay, in both
        assert torch.equal(tb[key], before[key]) == (key not in moved), key
        torch.testing.assert_close(tb[key], ta[key], rtol=0, atol=1e-7, msg=key)
    with pytest.raises(ValueError, match="tau"):
        PolyakUpdate(b.loss, tau=0.0)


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
