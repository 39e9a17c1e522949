"""The learner section of ``whipple-rl bench`` (quick form: no compilation, stand-in env)."""
from whipple_rl.trainers import bench


def test_quick_learner_bench_reports_update_times_and_a_training_run():
    out = bench.run(quick=True)
    assert out["sac_update_compiled"] is False
    for key in ("sac_update_ms_eager", "sac_update_ms", "sac_compile_s", "train_env_steps_per_s",
                "train_updates_per_s"):
        assert out[key] > 0, key
    assert abs(out["sac_update_speedup"] - out["sac_update_ms_eager"] / out["sac_update_ms"]) < 0.01
    # one update of 2 x 128 networks is milliseconds, not seconds or microseconds
    assert 0.5 < out["sac_update_ms_eager"] < 1000


def test_bench_lists_the_learner_section():
    from whipple_rl.bench import SECTIONS

    assert "whipple_rl.trainers.bench" in SECTIONS
