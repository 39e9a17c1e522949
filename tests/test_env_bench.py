"""The envs section of `whipple-rl bench` runs and reports its numbers (quick mode)."""
import pytest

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


def test_independent_rate_counts_every_step_once_over_the_slowest_process():
    """Per chunk, all processes' steps over the slowest one's time; the fastest chunk counts
    (a step counted twice, or a chunk's time taken from the faster process, changes the number)."""
    times = [[1.0, 0.5], [0.8, 2.0]]            # process 0 and 1, chunks 0 and 1
    assert bench.independent_rate(times, per=10) == pytest.approx(2 * 10 / 1.0)
    assert bench.independent_rate([[0.5, 0.25]], per=10) == pytest.approx(40.0)
    with pytest.raises(ValueError):
        bench.independent_rate([[1.0], [1.0, 2.0]], per=10)


def test_independent_processes_run_and_report_a_rate():
    """The forked processes start, step and report (no timing bound: machines are noisy)."""
    for n in (1, 2):
        assert bench.measure_independent(20, num_processes=n, chunks=2) > 0
