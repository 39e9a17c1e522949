"""The LQR baseline with the real Exudyn bicycle: cached models, stability, roll-rate rejection."""
import numpy as np
import pytest

from whipple_rl.control import LinearModels, LQRController, benchmark_model
from whipple_rl.control.linearize import DEFAULT_SPEEDS, Q_LATERAL, linearize_simulation
from whipple_rl.control.models import BENCHMARK_TO_SIM_SIGNS

bicycle = pytest.importorskip("whipple_rl.bicycle")


@pytest.fixture(scope="module")
def sim():
    return bicycle.BicycleSimulation()


@pytest.fixture(scope="module")
def cached():
    return LinearModels.load()


def test_cache_covers_the_evaluation_range(cached):
    assert cached.speeds[0] <= 2.0 and cached.speeds[-1] >= 7.0
    assert np.allclose(cached.speeds, DEFAULT_SPEEDS)
    assert cached.dt == pytest.approx(0.05)


def test_cache_regenerates(sim, cached):
    # regenerate one speed now and compare with the shipped data
    fresh = linearize_simulation([4.5], sim=sim)
    A, B = cached.at(4.5)
    np.testing.assert_allclose(fresh.A[0], A, atol=1e-6)
    np.testing.assert_allclose(fresh.B[0], B, atol=1e-6)


def test_cache_agrees_with_the_published_benchmark(cached):
    # independent cross-check: benchmark equations + the same PD drive, zero-order hold
    # up to 8 m/s: above, the fast steer (castering) mode, |lambda| > 25 1/s, is resolved by the
    # 5 ms integrator steps only roughly and depends on its numerical damping
    m = cached.subset(cached.speeds[cached.speeds <= 8.0])
    ref = benchmark_model(m.speeds, dt=m.dt, signs=BENCHMARK_TO_SIM_SIGNS)
    np.testing.assert_allclose(m.A, ref.A, rtol=1e-2, atol=1e-2)
    # the slow part (all rows but steer_rate, responses to positions) closely
    np.testing.assert_allclose(m.A[:, :5, :4], ref.A[:, :5, :4], rtol=1e-2, atol=3e-3)
    # the input column differs by the integrator's treatment of the set-angle jump (< 15 %)
    np.testing.assert_allclose(m.B, ref.B, rtol=0.15, atol=1e-3)


def test_gain_schedule_is_stable_at_every_scheduled_speed(cached):
    c = LQRController("prop")
    assert np.array_equal(c.speeds, cached.speeds)
    for v, A, B, K in zip(cached.speeds, cached.A, cached.B, c.schedule.K):
        rho = np.abs(np.linalg.eigvals(A - np.outer(B, K))).max()
        assert rho < 1.0, f"unstable closed loop at {v} m/s (spectral radius {rho})"
    assert c.schedule.spectral_radii.max() < 1.0


@pytest.mark.parametrize("speed", [2.0, 4.5, 7.0])
def test_rejects_initial_roll_rate_on_straight_path(sim, speed):
    c = LQRController("alt1")  # observation with the yaw angle; straight path along x
    names = c.feature_names
    sim.reset(bicycle.minimal_state(speed=speed, roll_rate=0.05))
    ds = speed * 0.4
    roll, y = [], []
    for _ in range(200):  # 10 s
        q = sim.q
        # straight path along the global x-axis: t_Pi = lateral coordinate of (x_P + i ds, 0)
        px = q[0] + ds * np.arange(5)
        t = -np.sin(q[2]) * (px - q[0]) + np.cos(q[2]) * (0.0 - q[1])
        obs = np.concatenate([q, t])
        assert len(obs) == len(names)
        res = sim.step(float(c(obs)))
        assert res.ok, res.message
        roll.append(res.q[3])
        y.append(res.q[1])
    roll, y = np.abs(roll), np.abs(y)
    assert roll.max() < 0.05, roll.max()
    assert y.max() < 0.2, y.max()
    # settled after 10 s: back on the path, upright, quiet
    assert y[-20:].max() < 5e-3 and roll[-20:].max() < 2e-3
    assert np.abs(sim.q[list(Q_LATERAL)]).max() < 0.01


def test_cache_was_made_with_the_current_simulation_defaults(cached):
    from dataclasses import asdict

    cfg = asdict(bicycle.SimulationConfig())
    stale = {k: (cached.meta.get(k), v) for k, v in cfg.items()
             if not isinstance(v, dict) and cached.meta.get(k) != str(v)}
    assert not stale, (f"lqr_models.npz was made with other simulation settings {stale}; regenerate it: "
                       f"python -m whipple_rl.control.linearize")


def test_a_crash_that_leaves_the_speed_schedule_ends_as_a_failure_not_an_error():
    # a path that starts with a tight arc at 7 m/s and a soft path weight: the bicycle falls, the
    # steer slews round and the observed speed leaves the schedule (1..11 m/s; here it even turns
    # negative). The ride must end as the failure it is, as for an agent (issue 7)
    import warnings

    evaluation = pytest.importorskip("whipple_rl.evaluation")
    from whipple_rl.paths import Arc, Line, Path

    c = LQRController("prop", weights={"y": 1 / 0.1 ** 2})
    path = Path([Arc(10.0, np.pi / 2), Line(40.0)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = evaluation.ride(c, path, 7.0, duration=6.0)
    assert r.failed and r.failure_reason in ("roll", "distance"), r.failure_reason
    # the scenario does reach the out-of-range branch (else it tests nothing)
    assert any("outside the scheduled range" in str(w.message) for w in caught)


@pytest.mark.parametrize("speed", [2.0, 4.5, 7.0])
def test_rides_random_part4_paths(speed):
    # issue 7: random paths of the last curriculum part (30 s rides, as the evaluation rides them)
    sweeps = pytest.importorskip("whipple_rl.evaluation.sweeps")
    from whipple_rl.evaluation import ride

    path = sweeps.random_eval_path(seed=0, speed_index=int(round((speed - 2.0) / 0.25)))
    r = ride(LQRController("prop"), path, speed, duration=30.0)
    assert not r.failed and r.completed, r.failure_reason
    assert r.mean_distance < 0.1 and r.max_distance < 1.5, (r.mean_distance, r.max_distance)


@pytest.mark.slow
def test_rides_the_benchmark_path_at_every_paper_speed():
    # issue 7: once around the benchmark path at 2..7 m/s in 0.25 m/s steps without failing (about 70 s on one core)
    from whipple_rl.evaluation import ride
    from whipple_rl.paths import benchmark_path

    c, path = LQRController("prop"), benchmark_path()
    for speed in np.arange(2.0, 7.0 + 1e-9, 0.25):
        r = ride(c, path, float(speed))
        assert not r.failed and r.completed, (speed, r.failure_reason)
        assert r.mean_distance < 0.1 and r.max_distance < 0.5, (speed, r.mean_distance, r.max_distance)
