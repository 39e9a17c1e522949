"""The LQR as a torch module and the residual agent (a learned correction to the LQR's steering)."""
import argparse
import math
import warnings

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from whipple_rl.control import load_lqr
from whipple_rl.control.lqr import energy_speed
from whipple_rl.control.lqr_module import LQRModule, lqr_module
from whipple_rl.settings import feature_names
from whipple_rl.trainers.agent import deterministic_actor
from whipple_rl.trainers.checkpoint import deployed_module, deployed_record
from whipple_rl.trainers.collection import default_env_factory, run_env_factory
from whipple_rl.trainers.residual import (SPEED_REF, ResidualAction, ResidualActor, ResidualEnvFactory, check_bound,
                                          check_penalty, check_residual, check_speed_power, residual_actor,
                                          speed_index, speed_scale)
from whipple_rl.trainers.trainer import TrainConfig


@pytest.mark.parametrize("settings", ["prop", "relcurv", "alt1"])
def test_lqr_module_gives_the_controllers_steering(settings, plausible_observations):
    obs = plausible_observations(settings)
    expected = load_lqr(settings)(obs)
    module = lqr_module(settings)
    got = module(torch.as_tensor(obs, dtype=torch.float32)).numpy()
    assert got.shape == (len(obs), 1)
    assert np.abs(expected).max() > 0.05                 # the observations ask for real steering
    np.testing.assert_allclose(got[:, 0], expected, atol=2e-5)


def test_lqr_module_exports_and_clamps_unscheduled_speeds(plausible_observations):
    module = lqr_module("relcurv")
    obs = torch.as_tensor(plausible_observations("relcurv", 8), dtype=torch.float32)
    program = torch.export.export(module, (obs,))
    np.testing.assert_allclose(program.module()(obs).numpy(), module(obs).numpy(), atol=1e-6)
    fast = obs.clone()
    fast[:, feature_names("relcurv").index("speed")] = 30.0   # beyond the grid (11 m/s): clamped, finite
    assert torch.isfinite(module(fast)).all()
    with pytest.raises(ValueError, match="velocity-scaled preview"):
        lqr_module("alt2")


def test_energy_speed_is_the_same_in_torch():
    v, roll, steer = np.array([2.0, 5.0, 7.0]), np.array([0.0, 0.2, -0.3]), np.array([0.05, -0.1, 0.2])
    expected = energy_speed(v, roll, steer)
    got = energy_speed(*(torch.as_tensor(a) for a in (v, roll, steer)), xp=torch).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-12)


@pytest.fixture(scope="module")
def residual_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ResidualEnvFactory(default_env_factory, 20.0)("relcurv", seed=3)


def test_residual_env_adds_the_lqr_and_keeps_the_correction(residual_env):
    env = residual_env
    assert float(env.action_spec.high.max()) == pytest.approx(math.radians(20.0))
    check_env_specs(env)
    lqr = load_lqr("relcurv")
    td = env.reset()
    obs = td["observation"].numpy()
    td["action"] = torch.full((1,), 0.1)
    applied = env.transform[-1].inv(td.clone())["action"]
    assert float(applied) == pytest.approx(float(lqr(obs)) + 0.1, abs=1e-6)
    roll = env.rollout(20, policy=lambda td: td.set("action", torch.full((1,), -0.05)))
    assert torch.allclose(roll["action"], torch.full_like(roll["action"], -0.05))   # the correction is stored


def test_residual_action_clips_the_sum_and_checks_its_bound():
    tf = ResidualAction(lambda obs: np.full(obs.shape[:-1], 1.2), bound=0.5)
    from tensordict import TensorDict

    td = TensorDict({"observation": torch.zeros(3), "action": torch.full((1,), 0.4)}, [])
    assert float(tf.inv(td)["action"]) == pytest.approx(math.radians(70.0))
    with pytest.raises(ValueError, match="bound"):
        ResidualAction(lambda o: 0.0, bound=0.0)
    for bad in (0, -5.0, 200.0, True, "20"):
        with pytest.raises(ValueError, match="residual bound"):
            check_bound(bad)
    assert check_residual("relcurv", 20) == 20.0
    with pytest.raises(ValueError, match="velocity-scaled preview"):
        check_residual("alt2", 20)


def test_residual_actor_is_the_lqr_plus_the_correction(plausible_observations):
    obs = torch.as_tensor(plausible_observations("relcurv", 16), dtype=torch.float32)
    correction = deterministic_actor(len(feature_names("relcurv")), (8, 8), limit=math.radians(20.0))
    actor = residual_actor(correction, "relcurv")
    expected = (lqr_module("relcurv")(obs) + correction(obs)).clamp(-math.radians(70), math.radians(70))
    torch.testing.assert_close(actor(obs), expected)
    assert isinstance(actor.prior, LQRModule)


def test_deployed_record_of_a_residual_agent_loads_with_the_lqr(plausible_observations):
    n_obs = len(feature_names("relcurv"))
    net = deterministic_actor(n_obs, (8,), limit=math.radians(20.0)).net
    common = dict(n_obs=n_obs, hidden=(8,), limit=math.radians(20.0), settings="relcurv", preset="fast",
                  steps=1, seed=0, deployed_kind="best", curriculum_complete=False, validation_error=None)
    plain = deployed_module(deployed_record(net.state_dict(), **common))
    residual = deployed_module(deployed_record(net.state_dict(), **common, residual_prior="lqr"))
    assert isinstance(residual, ResidualActor) and not isinstance(plain, ResidualActor)
    obs = torch.as_tensor(plausible_observations("relcurv", 4), dtype=torch.float32)
    torch.testing.assert_close(residual(obs), (lqr_module("relcurv")(obs) + plain(obs)).clamp(-math.radians(70), math.radians(70)),
                               atol=1e-6, rtol=0)
    from whipple_rl.trainers.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match="unknown residual prior"):
        deployed_module(deployed_record(net.state_dict(), **common, residual_prior="pid"))


def test_train_config_and_cli_choose_the_residual_factory():
    assert run_env_factory(TrainConfig()) is default_env_factory
    factory = run_env_factory(TrainConfig(residual_lqr_deg=15.0))
    assert isinstance(factory, ResidualEnvFactory) and factory.bound_deg == 15.0
    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = config_from_args(parser.parse_args(["--settings", "relcurv", "--residual-lqr", "15", "--total-steps", "10",
                                                  "--out", "unused"]))
    assert cfg.residual_lqr_deg == 15.0 and "--residual-lqr 15.0" in cfg.command


def test_residual_penalty_lowers_the_reward_by_the_squared_correction():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = ResidualEnvFactory(default_env_factory, 20.0)("relcurv", seed=5)
        penalised = ResidualEnvFactory(default_env_factory, 20.0, penalty=0.5)("relcurv", seed=5)
    bound = math.radians(20.0)
    corrections = torch.linspace(-bound, bound, 6)
    rewards = []
    for env in (plain, penalised):
        td = env.reset()
        out = []
        for c in corrections:
            td["action"] = c.reshape(1)
            td = env.step(td)
            out.append(float(td["next", "reward"]))
            td = td["next"].exclude("reward", "done", "terminated", "truncated")
        rewards.append(np.array(out))
    expected = rewards[0] - 0.5 * (corrections.numpy() / bound) ** 2
    np.testing.assert_allclose(rewards[1], expected, atol=1e-5)
    assert rewards[1][0] < rewards[0][0] - 0.4   # the full bound costs w = 0.5


def test_residual_penalty_is_checked_and_needs_a_residual_agent(tmp_path):
    for bad in (-0.1, float("nan"), True, "1"):
        with pytest.raises(ValueError, match="residual penalty"):
            check_penalty(bad)
        with pytest.raises(ValueError, match="residual penalty"):
            ResidualAction(lambda o: 0.0, bound=0.3, penalty=bad)
    from whipple_rl.trainers.trainer import train

    with pytest.raises(ValueError, match="needs a residual agent"):
        train(TrainConfig(settings="relcurv", residual_penalty=0.2, out_dir=str(tmp_path / "run"), progress=False))
    assert not (tmp_path / "run").exists()   # refused before anything is written
    cfg = train_config_of("--residual-lqr", "20", "--residual-penalty", "0.3")
    assert cfg.residual_penalty == 0.3 and "--residual-penalty 0.3" in cfg.command
    assert run_env_factory(cfg).penalty == 0.3


def test_speed_scale_is_a_power_of_the_speed_over_7_m_s():
    v = torch.tensor([-1.0, 0.0, 2.0, 3.5, 7.0, 9.0])
    torch.testing.assert_close(speed_scale(v, 2.0), torch.tensor([0.0, 0.0, (2 / 7) ** 2, 0.25, 1.0, 1.0]))
    torch.testing.assert_close(speed_scale(v, 0.0), torch.ones(6))
    assert SPEED_REF == 7.0
    for bad in (-1.0, 9.0, float("inf"), True, "2"):
        with pytest.raises(ValueError, match="speed power"):
            check_speed_power(bad)
    assert speed_index("relcurv") == feature_names("relcurv").index("speed")
    with pytest.raises(ValueError, match="observed speed.*'prop'"):
        speed_index("prop")


def test_speed_scheduled_residual_env_applies_the_scaled_correction():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = ResidualEnvFactory(default_env_factory, 20.0, speed_power=2.0)("relcurv", seed=3)
    lqr = load_lqr("relcurv")
    at = feature_names("relcurv").index("speed")
    for speed in (2.0, 7.0):
        td = env.reset({"speed": speed}) if False else env.reset()
        obs = td["observation"].numpy()
        td["action"] = torch.full((1,), 0.2)
        applied = float(env.transform[-1].inv(td.clone())["action"])
        scale = min(1.0, max(0.0, float(obs[at])) / 7.0) ** 2
        assert scale < 0.95                                    # the schedule is active at this ride's speed
        assert applied == pytest.approx(float(lqr(obs)) + scale * 0.2, abs=1e-6)
    roll = env.rollout(10, policy=lambda td: td.set("action", torch.full((1,), -0.05)))
    assert torch.allclose(roll["action"], torch.full_like(roll["action"], -0.05))   # the unscaled correction is stored


def test_speed_scheduled_residual_actor_and_deployed_record(plausible_observations):
    obs = torch.as_tensor(plausible_observations("relcurv", 16), dtype=torch.float32)
    n_obs = len(feature_names("relcurv"))
    correction = deterministic_actor(n_obs, (8, 8), limit=math.radians(20.0))
    actor = residual_actor(correction, "relcurv", speed_power=2.0)
    scale = speed_scale(obs[:, speed_index("relcurv"):][:, :1], 2.0)
    assert float(scale.min()) < 0.9
    expected = (lqr_module("relcurv")(obs) + scale * correction(obs)).clamp(-math.radians(70), math.radians(70))
    torch.testing.assert_close(actor(obs), expected)
    with pytest.raises(ValueError, match="speed_at"):
        ResidualActor(lqr_module("relcurv"), correction, speed_power=1.0)
    common = dict(n_obs=n_obs, hidden=(8, 8), limit=math.radians(20.0), settings="relcurv", preset="fast",
                  steps=1, seed=0, deployed_kind="best", curriculum_complete=False, validation_error=None,
                  residual_prior="lqr")
    record = deployed_record(correction.net.state_dict(), **common, residual_speed_power=2.0)
    torch.testing.assert_close(deployed_module(record)(obs), expected, atol=1e-6, rtol=0)
    old = deployed_record(correction.net.state_dict(), **common)
    del old["residual_speed_power"]                       # a record written before the schedule existed
    assert deployed_module(old).speed_power == 0.0


def test_residual_speed_power_is_checked_and_needs_a_residual_agent_with_a_speed(tmp_path):
    from whipple_rl.trainers.trainer import train

    with pytest.raises(ValueError, match="needs a residual agent"):
        train(TrainConfig(settings="relcurv", residual_speed_power=2.0, out_dir=str(tmp_path / "a"), progress=False))
    with pytest.raises(ValueError, match="speed power"):
        train(TrainConfig(settings="relcurv", residual_lqr_deg=20, residual_speed_power=-1.0,
                          out_dir=str(tmp_path / "b"), progress=False))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    cfg = train_config_of("--residual-lqr", "20", "--residual-speed-power", "2")
    assert cfg.residual_speed_power == 2.0 and "--residual-speed-power 2.0" in cfg.command
    assert run_env_factory(cfg).speed_power == 2.0


def test_export_reschedules_a_shipped_residual_agent(tmp_path, plausible_observations):
    from whipple_rl.assets import SHIPPED_AGENTS
    from whipple_rl.explain.cli_export import export_run
    from whipple_rl.policy_file import load_policy_file, read_policy_metadata

    if not SHIPPED_AGENTS["pretrained"].is_file():
        pytest.skip("no shipped agent")
    shipped = float(read_policy_metadata(SHIPPED_AGENTS["pretrained"]).get("residual_speed_power") or 0.0)
    with pytest.warns(UserWarning, match="not symmetrised"):   # the shipped file is symmetrised
        plain, meta = export_run("pretrained", tmp_path / "u.pt", speed_power=0.0)
    assert meta["residual_speed_power"] == 0.0 and "trained_residual_speed_power" not in meta   # trained so
    assert meta["source"] == "pretrained" and meta["training_steps"] == read_meta_steps()
    scheduled, meta = export_run(plain, tmp_path / "s.pt", speed_power=2.0)
    assert meta["residual_speed_power"] == 2.0 and meta["trained_residual_speed_power"] == 0.0
    with pytest.warns(UserWarning, match="not symmetrised"):
        as_trained, meta = export_run("pretrained", tmp_path / "a.pt")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)   # kept symmetrised: nothing to warn about
        warnings.filterwarnings("ignore", message="No complete tensor")   # torch.export's own
        export_run("pretrained", tmp_path / "k.pt", symmetrize=True)
    assert meta["residual_speed_power"] == shipped == 2.0 and meta["trained_residual_speed_power"] == 0.0
    obs = torch.as_tensor(plausible_observations("relcurv", 16), dtype=torch.float32)
    at = speed_index("relcurv")
    obs = torch.cat([0.05 * obs[:, :at], obs[:, at:at + 1], 0.05 * obs[:, at + 1:]], dim=1)   # small errors
    unscheduled = load_policy_file(plain).module(obs)
    lqr = lqr_module("relcurv")(obs)
    scale = speed_scale(obs[:, at:at + 1], 2.0)
    free = unscheduled.abs() < math.radians(70) - 1e-3        # rows where the full correction is not clipped
    assert int(free.sum()) >= 8 and float(scale.min()) < 0.9
    expected = (lqr + scale * (unscheduled - lqr)).clamp(-1.2217305, 1.2217305)
    torch.testing.assert_close(load_policy_file(scheduled).module(obs)[free], expected[free], atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="pass --out"):
        export_run("pretrained")
    if SHIPPED_AGENTS["pretrained-prop"].is_file():
        with pytest.raises(ValueError, match="pretrained-prop.*needs a residual agent"):
            export_run("pretrained-prop", tmp_path / "p.pt", speed_power=2.0)
        assert not (tmp_path / "p.pt").exists()


def read_meta_steps():
    from whipple_rl.assets import SHIPPED_AGENTS
    from whipple_rl.policy_file import read_policy_metadata

    return read_policy_metadata(SHIPPED_AGENTS["pretrained"])["training_steps"]


def train_config_of(*flags):
    """The TrainConfig that ``whipple-rl train --settings relcurv FLAGS`` makes (no run started)."""
    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return config_from_args(parser.parse_args(["--settings", "relcurv", *flags, "--total-steps", "10", "--out", "unused"]))


def test_a_residual_run_records_its_schedule_and_resume_refuses_another(tmp_path):
    from whipple_rl.trainers.checkpoint import CheckpointError, load_actor_record
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import train

    common = dict(settings="relcurv", residual_lqr_deg=20, export=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = train(standin_config(tmp_path, total_steps=300, residual_speed_power=2.0, **common))
    assert result.status == "done" and result.summary["residual_speed_power"] == 2.0
    record, _ = load_actor_record(tmp_path)
    assert record["residual_speed_power"] == 2.0 and deployed_module(record).speed_power == 2.0
    for changed, flag in ((dict(residual_speed_power=0.0), "--residual-speed-power"),
                          (dict(residual_speed_power=2.0, residual_penalty=0.5), "--residual-penalty")):
        with pytest.raises(CheckpointError, match=f"resume with the same {flag}"):
            train(standin_config(tmp_path, total_steps=400, resume=True, **common, **changed))


def test_a_run_exports_its_policy_symmetrised_and_scheduled_as_export_would(tmp_path, plausible_observations):
    """export_symmetrize and export_speed_power make policy.pt what 'whipple-rl export --symmetrize
    --residual-speed-power 2' writes from the same run: the same steering, mirror-symmetric, and the
    metadata says how."""
    from whipple_rl.explain.cli_export import export_run
    from whipple_rl.policy_file import load_policy_file, read_policy_metadata
    from whipple_rl.settings import mirror_signs
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import train

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = train(standin_config(tmp_path, total_steps=300, settings="relcurv", residual_lqr_deg=20,
                                      export_symmetrize=True, export_speed_power=2.0))
    assert result.status == "done"
    meta = read_policy_metadata(tmp_path / "policy.pt")
    assert meta["mirror_symmetrized"] is True and meta["residual_speed_power"] == 2.0
    assert meta["trained_residual_speed_power"] == 0.0
    again, _ = export_run(tmp_path, tmp_path / "again.pt", symmetrize=True, speed_power=2.0)
    obs = torch.as_tensor(plausible_observations("relcurv", 16), dtype=torch.float32)
    ours = load_policy_file(tmp_path / "policy.pt").module(obs)
    torch.testing.assert_close(ours, load_policy_file(again).module(obs), atol=1e-6, rtol=0)
    signs = torch.as_tensor(mirror_signs("relcurv"), dtype=torch.float32)
    torch.testing.assert_close(load_policy_file(tmp_path / "policy.pt").module(obs * signs), -ours, atol=1e-6, rtol=0)


def test_export_speed_power_is_checked_and_needs_a_residual_agent(tmp_path):
    from whipple_rl.trainers.trainer import train

    with pytest.raises(ValueError, match="export_speed_power needs a residual agent"):
        train(TrainConfig(settings="relcurv", export_speed_power=2.0, out_dir=str(tmp_path / "a"), progress=False))
    with pytest.raises(ValueError, match="speed power"):
        train(TrainConfig(settings="relcurv", residual_lqr_deg=20, export_speed_power=9.0,
                          out_dir=str(tmp_path / "b"), progress=False))
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
