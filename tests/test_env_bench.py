"""The envs section of `whipple-rl bench` runs and reports its numbers (quick mode)."""
from whipple_rl.envs import bench


def test_bench_quick_reports_rates_and_ratios():
    out = bench.run(quick=True, context={"control_steps_per_s": 800.0})
    assert out["env_steps_per_s"] > 0 and out["env_sim_steps_per_s"] > 0 and out["env_training_keys_steps_per_s"] > 0
    assert 0.0 < out["env_sim_share"] <= 1.0
    assert out["env_vs_sim_ratio"] == out["env_steps_per_s"] / out["env_sim_steps_per_s"]
    assert out["env_overhead_ratio"] == out["env_steps_per_s"] / 800.0
    assert all(isinstance(v, float) for v in out.values())
