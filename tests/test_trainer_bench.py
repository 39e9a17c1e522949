"""The learner section of ``whipple-rl bench`` (quick form: no compilation, stand-in env)."""
from whipple_rl.trainers import bench


def test_quick_learner_bench_reports_update_times_and_a_training_run():
    out = bench.run(quick=True)
    assert out["sac_update_compiled"] is False
    for key in ("sac_update_ms_eager", "sac_update_ms", "sac_compile_s", "train_env_steps_per_s",
                "train_updates_per_s", "sac_update_ms_eager_layer_norm", "sac_update_ms_layer_norm"):
        assert out[key] > 0, key
    assert abs(out["sac_update_speedup"] - out["sac_update_ms_eager"] / out["sac_update_ms"]) < 0.01
    # one update of 2 x 128 networks is milliseconds, not seconds or microseconds
    assert 0.5 < out["sac_update_ms_eager"] < 1000


def test_layer_norm_critics_are_measured_with_their_own_networks(monkeypatch):
    """The LayerNorm keys come from a preset whose critics have LayerNorm (the default recipe's)."""
    seen = []
    real = bench.build_sac

    def spy(n_obs, preset, **kw):
        seen.append(preset.critic_layer_norm)
        return real(n_obs, preset, **kw)

    monkeypatch.setattr(bench, "build_sac", spy)
    out = bench.measure_sac_update(n_updates=4, compile=False, critic_layer_norm=True)
    assert seen == [True, True] and out["sac_update_ms_eager"] > 0


def test_bench_lists_the_learner_section():
    from whipple_rl.bench import SECTIONS

    assert "whipple_rl.trainers.bench" in SECTIONS


def test_random_batches_are_reproducible_samples_of_the_given_size():
    a, b = bench.random_batches(2, 8, n_obs=12, seed=3), bench.random_batches(2, 8, n_obs=12, seed=3)
    assert len(a) == 2 and a[0]["observation"].shape == (8, 12) and a[0]["next", "reward"].shape == (8, 1)
    assert (a[1]["observation"] == b[1]["observation"]).all()
    assert not (a[0]["observation"] == a[1]["observation"]).all()
    assert a[0]["action"].abs().max() <= 1.2


def test_bench_json_keeps_stdout_one_json_object(monkeypatch, capsys):
    """TorchRL logs INFO lines to stdout (e.g. when a replay buffer's storage is made); with --json
    they must not end up between the numbers."""
    import argparse
    import io
    import json
    import logging

    from whipple_rl import bench as cli_bench

    torchrl_logger = logging.getLogger("torchrl")
    level = torchrl_logger.level
    seen = io.StringIO()
    handler = logging.StreamHandler(seen)   # stands for TorchRL's own handler on stdout

    def collect(quick=False):
        torchrl_logger.info("Initialized LazyTensorStorage")
        return {"control_steps_per_s": 1.0}

    monkeypatch.setattr(cli_bench, "collect", collect)
    monkeypatch.delenv("RL_LOGGING_LEVEL", raising=False)
    torchrl_logger.addHandler(handler)
    try:
        assert cli_bench.run(argparse.Namespace(json=True, quick=True)) == 0
        assert json.loads(capsys.readouterr().out) == {"control_steps_per_s": 1.0}
        assert seen.getvalue() == ""
        # read by torchrl where it is imported later: the training section's worker processes
        import os

        assert os.environ["RL_LOGGING_LEVEL"] == "WARNING"
    finally:
        torchrl_logger.removeHandler(handler)
        torchrl_logger.setLevel(level)
