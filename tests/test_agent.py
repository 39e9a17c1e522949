"""The learner's networks: fixed observation scale, deterministic actor from a training state."""
import math

import pytest
import torch

from whipple_rl.settings import feature_names
from whipple_rl.trainers.agent import (FEATURE_DIVISORS, ObservationScale, build_sac, check_fast_update,
                                       deterministic_actor, observation_scale, sac_update)
from whipple_rl.trainers.presets import PRESETS


@pytest.mark.parametrize("settings,n", [("prop", 16), ("alt1", 15)])
def test_observation_scale_follows_the_feature_names(settings, n):
    scale = observation_scale(settings, n)
    names = feature_names(settings)
    assert len(scale) == n
    for name, s in zip(names, scale):
        assert s == pytest.approx(1.0 / FEATURE_DIVISORS.get(name, 1.0))
    assert scale[names.index("x_P")] == pytest.approx(0.01)
    assert scale[names.index("roll")] == 1.0 and scale[names.index("t_P3")] == 1.0
    assert observation_scale(settings, n + 1) is None      # another layout: no scale
    assert observation_scale("no-such-settings", n) is None


def test_scaled_networks_see_scaled_inputs_and_the_deployed_actor_matches():
    scale = observation_scale("prop", 16)
    sac = build_sac(16, PRESETS["fast"].with_(hidden=(16, 16)), obs_scale=scale)
    net = sac.actor_net
    assert isinstance(net[0], ObservationScale)
    obs = torch.randn(5, 16) * 3
    obs[:, 0] += 300.0                                        # 300 m along x
    with torch.no_grad():
        loc, _ = net(obs)
        loc_manual, _ = torch.nn.Sequential(*list(net)[1:])(obs * torch.tensor(scale))
    torch.testing.assert_close(loc, loc_manual)
    det = deterministic_actor(16, (16, 16), net.state_dict())
    assert isinstance(det.net[0], ObservationScale)
    torch.testing.assert_close(det(obs), math.radians(70) * torch.tanh(loc))
    # the critics scale too: Q changes little when x_P moves by 1 m
    q = sac.loss.qvalue_network
    with torch.no_grad():
        a = torch.zeros(5, 1)
        params = sac.loss.qvalue_network_params[0]
        with params.to_module(q):
            from tensordict import TensorDict
            td0 = q(TensorDict({"observation": obs, "action": a}, [5]))["state_action_value"]
            obs2 = obs.clone(); obs2[:, 0] += 1.0
            td1 = q(TensorDict({"observation": obs2, "action": a}, [5]))["state_action_value"]
    assert (td1 - td0).abs().max() < 0.1


def test_unscaled_state_loads_as_before():
    det = deterministic_actor(16, (8,))
    state = det.net.state_dict()
    assert "0.scale" not in state
    again = deterministic_actor(16, (8,), state)
    obs = torch.randn(3, 16)
    torch.testing.assert_close(again(obs), det(obs))


def test_fallback_agent_prefers_a_later_curriculum_part():
    from whipple_rl.trainers.validation import better_fallback as _better_fallback

    assert _better_fallback(1, 0.3, None)
    best = {"validation_part": 2, "validation_error": 0.10}
    assert not _better_fallback(1, 0.01, best)     # easier ranges never win
    assert _better_fallback(3, 0.50, best)         # harder ranges win
    assert _better_fallback(2, 0.09, best) and not _better_fallback(2, 0.11, best)
    assert _better_fallback(2, 0.2, {"validation_error": 0.1})   # records without a part count as part 1


def test_target_entropy_reaches_the_loss_and_reads_as_steering_noise():
    from torchrl.modules import TanhNormal

    from whipple_rl.trainers.agent import STEER_LIMIT, steer_std_at_entropy
    from whipple_rl.trainers.presets import Preset

    assert float(build_sac(12, PRESETS["fast"]).loss.target_entropy) == pytest.approx(-1.0)  # SAC's -dim(action)
    sac = build_sac(12, PRESETS["fast"].with_(target_entropy=-3.0))
    assert float(sac.loss.target_entropy) == pytest.approx(-3.0)
    assert math.degrees(steer_std_at_entropy(-1.0)) == pytest.approx(5.10, abs=0.01)
    assert math.degrees(steer_std_at_entropy(-3.0)) == pytest.approx(0.690, abs=0.001)
    torch.manual_seed(0)
    for entropy in (-1.0, -3.0):  # a TanhNormal with that standard deviation has that entropy
        std = steer_std_at_entropy(entropy)
        dist = TanhNormal(torch.zeros(50_000, 1), torch.full((50_000, 1), std / STEER_LIMIT),
                          low=-STEER_LIMIT, high=STEER_LIMIT)
        x = dist.rsample()
        assert float(-dist.log_prob(x).mean()) == pytest.approx(entropy, abs=0.03)
        assert float(x.std()) == pytest.approx(std, rel=0.03)
    with pytest.raises(ValueError, match="target_entropy"):
        Preset("x", target_entropy=float("nan"))
    d = PRESETS["fast"].to_dict()
    del d["target_entropy"]  # a run saved before the field existed
    assert Preset.from_dict(d).target_entropy is None


def test_critic_layer_norm_normalises_the_critics_hidden_layers_only():
    from whipple_rl.trainers.bench import random_batches
    from whipple_rl.trainers.presets import Preset

    torch.manual_seed(0)
    sac = build_sac(16, PRESETS["fast"].with_(hidden=(32, 24), critic_layer_norm=True), obs_scale=[1.0] * 16)
    q_norms = [m for m in sac.loss.qvalue_network.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert [m.normalized_shape for m in q_norms] == [(32,), (24,)]
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in sac.actor_net.modules())
    plain = build_sac(16, PRESETS["fast"].with_(hidden=(32, 24)), obs_scale=[1.0] * 16)
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in plain.loss.qvalue_network.modules())
    # the critics' LayerNorm weights are learned (they are among the critic optimiser's parameters)
    before = sac.loss.qvalue_network_params.clone()
    sac_update(sac, random_batches(1, 64, n_obs=16)[0])
    after = sac.loss.qvalue_network_params
    for layer in ("1", "4"):   # Linear, LayerNorm, ReLU, Linear, LayerNorm, ReLU, Linear
        key = ("module", "mlp", layer, "weight")
        assert not torch.equal(before.get(key), after.get(key))
    n_norm_params = sum(2 * m.normalized_shape[0] for m in q_norms)
    n_q = sum(v[0].numel() for v in after.values(True, True))   # one of the two stacked critics
    n_plain = sum(v[0].numel() for v in plain.loss.qvalue_network_params.values(True, True))
    assert n_q - n_plain == n_norm_params
    d = PRESETS["fast"].to_dict()
    del d["critic_layer_norm"]  # a run saved before the field existed
    assert Preset.from_dict(d).critic_layer_norm is False


def test_crossq_has_batch_renormalised_critics_and_no_target_critics():
    """Preset.crossq: TorchRL's CrossQLoss, BatchRenorm1d on the critics' input and hidden layers (the
    actor is unchanged), no target updater, Adam beta1 0.5; an update moves the critics and their
    running statistics; refused with LayerNorm critics and with the compiled update."""
    from torchrl.modules import BatchRenorm1d
    from torchrl.objectives import CrossQLoss

    from whipple_rl.trainers.bench import random_batches
    from whipple_rl.trainers.presets import Preset

    torch.manual_seed(0)
    sac = build_sac(16, PRESETS["fast"].with_(hidden=(32, 24), crossq=True), obs_scale=[1.0] * 16)
    assert isinstance(sac.loss, CrossQLoss) and sac.target_updater is None
    renorms = [m for m in sac.loss.qvalue_network.modules() if isinstance(m, BatchRenorm1d)]
    assert [m.num_features for m in renorms] == [17, 32, 24]
    assert not any(isinstance(m, BatchRenorm1d) for m in sac.actor_net.modules())
    assert all(g["betas"] == (0.5, 0.999) for o in (sac.optim_actor, sac.optim_critic, sac.optim_alpha)
               for g in o.param_groups)
    before = sac.loss.state_dict()
    before = {k: v.clone() for k, v in before.items()}
    sac_update(sac, random_batches(1, 64, n_obs=16)[0])
    after = sac.loss.state_dict()
    for name in ("mlp.1.0.weight", "mlp.0.running_mean", "mlp.1.1.running_var"):
        key = f"qvalue_network_params.module.{name}"
        assert not torch.equal(before[key], after[key]), key
    assert after["qvalue_network_params.module.mlp.0.num_batches_tracked"].tolist() == [1, 1]
    with pytest.raises(ValueError, match="choose one"):
        PRESETS["fast"].with_(crossq=True, critic_layer_norm=True)
    with pytest.raises(ValueError, match="CrossQ runs eagerly"):
        build_sac(16, PRESETS["fast"].with_(crossq=True), fast=True)
    check_fast_update(PRESETS["fast"].with_(crossq=True), fast=False)   # eager CrossQ and compiled SAC are fine
    check_fast_update(PRESETS["fast"], fast=True)
    d = PRESETS["fast"].to_dict()
    del d["crossq"]  # a run saved before the field existed
    assert Preset.from_dict(d).crossq is False
