"""The envs section of `whipple-rl bench` runs and reports its numbers (quick mode)."""
from whipple_rl.envs import bench


def test_bench_quick_reports_rates_and_ratios():
    out = bench.run(quick=True, context={"control_steps_per_s": 800.0})
    assert out["env_steps_per_s"] > 0 and out["parallel_env_steps_per_s"] > 0 and out["env_sim_steps_per_s"] > 0
    assert out["env_vs_sim_ratio"] == out["env_steps_per_s"] / out["env_sim_steps_per_s"]
    assert out["parallel_speedup"] == out["parallel_env_steps_per_s"] / out["env_steps_per_s"]
    assert out["env_overhead_ratio"] == out["env_steps_per_s"] / 800.0
    assert out["independent_speedup"] == out["independent_env_steps_per_s"] / out["env_steps_per_s"]
    assert out["independent_env_steps_per_s"] > 0
    assert all(isinstance(v, float) for v in out.values())


def test_independent_processes_count_every_step_once():
    """Two processes, 2 chunks of 20 steps each, one process: rates in the range two cores allow
    (a step counted twice, or a chunk's time taken from the faster process only, shows up here)."""
    single = bench.measure_env(40, chunks=2)
    one = bench.measure_independent(40, num_processes=1, chunks=2)
    two = bench.measure_independent(40, num_processes=2, chunks=2)
    assert 0.4 * single < one < 2.0 * single
    assert 0.4 * single < two < 2.5 * single
