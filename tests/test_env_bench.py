"""The envs section of `whipple-rl bench` runs and reports its numbers (quick mode)."""
from whipple_rl.envs import bench


def test_bench_quick_reports_rates_and_ratios():
    out = bench.run(quick=True, context={"control_steps_per_s": 1e9})   # the context is not read
    assert out["env_steps_per_s"] > 0 and out["env_control_steps_per_s"] > 0
    assert out["env_training_keys_steps_per_s"] > 0
    # the model's time is part of the env step's time, so the env is slower than the model on its steps
    assert out["env_model_steps_per_s"] > out["env_steps_per_s"]
    assert out["env_overhead_ratio"] == out["env_steps_per_s"] / out["env_model_steps_per_s"]
    assert 0.0 < out["env_overhead_ratio"] < 1.0
    assert all(isinstance(v, float) for v in out.values())


def test_control_stepper_runs_the_bicycle_sections_episodes():
    """The control loop restarts from the bicycle section's state every 40 steps, so the bicycle
    stays near upright however long it runs."""
    c = bench._ControlStepper()
    assert c.run(100) > 0.0
    assert abs(float(c.sim.q[3])) < 0.1 and c.sim.failed is False
