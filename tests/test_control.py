"""LQR machinery on the linear stand-in plant (benchmark equations + PD drive): fast, no Exudyn."""
import warnings

import numpy as np
import pytest

from whipple_rl.control import (GainSchedule, LinearModels, LQRController, LQRWeights, PreviewUse,
                                benchmark_model, dlqr, estimate_path, load_baseline, load_lqr,
                                steady_turn)
from whipple_rl.control.models import BENCHMARK_TO_SIM_SIGNS, benchmark_continuous, zoh
from whipple_rl.control.standin import preview_from_geometry, ride_linear
from whipple_rl.settings import SETTINGS, feature_names

SPEEDS = np.round(np.arange(1.5, 7.51, 0.25), 2)


@pytest.fixture(scope="module")
def models():
    return benchmark_model(SPEEDS, signs=BENCHMARK_TO_SIM_SIGNS)


@pytest.fixture(scope="module")
def controller(models):
    # the linear stand-in rides at a constant speed: schedule on the measured speed
    return LQRController("prop", models=models, speed_estimate="measured")


# ---------------------------------------------------------------- design
def test_dlqr_matches_riccati_recursion(models):
    A, B = models.at(4.0)
    w = LQRWeights()
    K, P = dlqr(A, B, w.Q, w.R)
    # independent: iterate the Riccati difference equation to convergence
    Pk = w.Q.copy()
    Bc = B[:, None]
    for _ in range(20000):
        Kk = np.linalg.solve(w.R + Bc.T @ Pk @ Bc, Bc.T @ Pk @ A)
        Pn = w.Q + A.T @ Pk @ (A - Bc @ Kk)
        if np.max(np.abs(Pn - Pk)) < 1e-10 * np.max(np.abs(Pn)):
            break
        Pk = Pn
    np.testing.assert_allclose(K, Kk, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(P, Pn, rtol=1e-5)


def test_zoh_against_fine_euler():
    Ac, Bc = benchmark_continuous(3.0)
    Ad, Bd = zoh(Ac, Bc, 0.05)
    x = np.array([0.1, 0.05, 0.02, -0.01, 0.1, 0.2])
    u, h, y = 0.03, 0.05 / 20000, x.copy()
    for _ in range(20000):
        y = y + h * (Ac @ y + Bc * u)
    np.testing.assert_allclose(Ad @ x + Bd * u, y, rtol=1e-3, atol=1e-7)


def test_benchmark_stand_in_reproduces_published_eigenvalues():
    # without the drive (P = D = 0) the roll/steer block has the benchmark's eigenvalues
    Ac, _ = benchmark_continuous(5.0, P=0.0, D=0.0)
    ev = np.sort_complex(np.linalg.eigvals(Ac[2:, 2:]))
    ref = np.sort_complex(np.array([-0.3229, -0.7753 + 4.4649j, -0.7753 - 4.4649j, -14.0784]))
    np.testing.assert_allclose(ev, ref, atol=2e-3)


def test_gain_schedule_is_stable_on_stand_in(models):
    gs = GainSchedule.design(models, LQRWeights())
    assert gs.spectral_radii.max() < 1.0
    # the open loop is unstable at low speed (weave) and with the stiff drive: the design matters
    A, _ = models.at(2.0)
    assert np.abs(np.linalg.eigvals(A)).max() > 1.0


def test_interpolated_gains_stabilise_between_grid_speeds(models):
    gs = GainSchedule.design(models.subset(SPEEDS[::2]), LQRWeights())  # 0.5 m/s grid
    for v in SPEEDS[1::2]:  # the models in between, not used in the design
        A, B = models.at(v)
        K, _, _ = gs.interpolate(v)
        assert np.abs(np.linalg.eigvals(A - np.outer(B, K))).max() < 1.0, v


def test_steady_turn_is_a_fixed_point_with_the_right_yaw_rate(models):
    for v in (2.0, 4.5, 7.0):
        A, B = models.at(v)
        x, u = steady_turn(A, B, v, models.dt)
        nxt = A @ x + B * u
        np.testing.assert_allclose(nxt[2:], x[2:], atol=1e-9)
        assert nxt[1] - x[1] == pytest.approx(v * models.dt, rel=1e-9)  # yaw rate = v * kappa
        # left turn (kappa > 0): lean left (roll < 0 in the simulation's signs), roughly v^2 kappa / g
        assert x[2] < 0 and abs(x[2]) == pytest.approx(v ** 2 / 9.81, rel=0.15)
        # kinematic steer angle about w kappa / cos(lambda)
        assert x[3] == pytest.approx(1.02 / np.cos(np.pi / 10), rel=0.05)


# ---------------------------------------------------------------- schedule edges
def test_interpolation_is_linear_and_exact_at_grid(models):
    gs = GainSchedule.design(models, LQRWeights())
    K, x, u = gs.interpolate(np.array([4.0, 4.125]))
    np.testing.assert_allclose(K[0], gs.K[SPEEDS.tolist().index(4.0)])
    i = SPEEDS.tolist().index(4.0)
    np.testing.assert_allclose(K[1], 0.5 * (gs.K[i] + gs.K[i + 1]))
    np.testing.assert_allclose(u[1], 0.5 * (gs.u_ss[i] + gs.u_ss[i + 1]))


def test_speed_outside_schedule_raises_or_warns(models):
    gs = GainSchedule.design(models.subset([2.0, 3.0, 4.0]), LQRWeights())
    with pytest.raises(ValueError, match="outside the scheduled range"):
        gs.interpolate(1.5)
    with pytest.raises(ValueError, match="outside the scheduled range"):
        gs.interpolate(np.array([3.0, 4.5]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        K, _, _ = gs.interpolate(4.05)  # within the tolerance: silent, nearest grid speed
    np.testing.assert_allclose(K, gs.K[-1])
    clamp = GainSchedule.design(models.subset([2.0, 3.0, 4.0]), LQRWeights(), out_of_range="clamp")
    with pytest.warns(RuntimeWarning, match="extrapolation"):
        K, _, _ = clamp.interpolate(6.0)
    np.testing.assert_allclose(K, clamp.K[-1])
    with pytest.raises(ValueError, match="finite"):
        gs.interpolate(float("nan"))


def test_controller_raises_for_speed_outside_schedule(models):
    c = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0])
    obs = np.zeros(len(c.feature_names))
    obs[c.feature_names.index("theta_F_rate")] = 6.0 / 0.35
    with pytest.raises(ValueError, match="outside the scheduled range"):
        c(obs)
    with pytest.raises(ValueError, match="not on the model grid"):
        LQRController("prop", models=models, speeds=[3.1])


def test_out_of_range_speed_errors_upright_and_clamps_in_a_crash(models):
    # default "auto": an unscheduled speed of an upright bicycle is the caller's mistake (error);
    # far from upright (falling: the observed speed swings) the ride must end as a failure,
    # so the nearest grid speed's gains are used, with a warning
    c = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0], speed_estimate="measured")
    assert c.out_of_range == "auto"
    f = c.feature_names.index
    obs = np.zeros((3, len(c.feature_names)))
    obs[:, f("theta_F_rate")] = 6.0 / 0.35
    obs[1, f("roll")] = 0.6        # falling
    obs[2, f("steer")] = -2.5      # steer slewed round in a crash
    with pytest.raises(ValueError, match="outside the scheduled range"):
        c(obs[0])
    with pytest.raises(ValueError, match="outside the scheduled range"):
        c(obs)  # one upright entry in a batch is enough
    for crash in obs[1:]:
        with pytest.warns(RuntimeWarning, match="nearest grid speed"):
            u, info = c.action(crash, return_info=True)
        K, _, _ = c.schedule.interpolate(4.0)
        assert u == pytest.approx(np.clip(-K @ info["state"], -np.radians(70), np.radians(70)))
    with pytest.warns(RuntimeWarning):
        assert c(obs[1:]).shape == (2,)
    # in range: no warning in any state
    ok = obs[1].copy()
    ok[f("theta_F_rate")] = 3.5 / 0.35
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c(ok)
    # strict: error in every state; clamp: warning in every state
    strict = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0], out_of_range="error",
                           speed_estimate="measured")
    with pytest.raises(ValueError, match="outside the scheduled range"):
        strict(obs[1])
    loose = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0], out_of_range="clamp",
                          speed_estimate="measured")
    with pytest.warns(RuntimeWarning, match="nearest grid speed"):
        loose(obs[0])
    with pytest.raises(ValueError, match="linear_region"):
        LQRController("prop", models=models, linear_region=(0.3,))


def test_bad_arguments_have_clear_errors(models):
    with pytest.raises(ValueError, match="weight u"):
        LQRWeights(u=0.0)
    with pytest.raises(ValueError, match="weight roll"):
        LQRWeights(roll=-1.0)
    with pytest.raises(ValueError, match="fit"):
        PreviewUse(fit="spline")
    with pytest.raises(ValueError, match="out_of_range"):
        LQRController("prop", models=models, out_of_range="extrapolate")
    with pytest.raises(ValueError, match="unknown settings"):
        LQRController("nope", models=models)
    c = LQRController("prop", models=models)
    with pytest.raises(ValueError, match="16 entries"):
        c(np.zeros(15))
    bad = np.zeros(16)
    bad[-1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        c(bad)
    with pytest.raises(ValueError, match="unknown baseline"):
        load_baseline("pid")


def test_models_roundtrip(tmp_path, models):
    p = models.save(tmp_path / "m.npz")
    back = LinearModels.load(p)
    np.testing.assert_array_equal(back.A, models.A)
    np.testing.assert_array_equal(back.B, models.B)
    assert back.dt == models.dt and back.meta["source"] == models.meta["source"]
    with pytest.raises(FileNotFoundError, match="linearize"):
        LinearModels.load(tmp_path / "missing.npz")


# ---------------------------------------------------------------- preview
@pytest.mark.parametrize("fit", ["arc", "quadratic", "cubic"])
@pytest.mark.parametrize("kappa", [0.0, 1 / 8.0, -1 / 20.0])
def test_estimate_path_on_exact_geometry(fit, kappa):
    for e_y, e_yaw, ds in [(0.3, 0.05, 0.8), (-0.2, -0.1, 1.8), (0.0, 0.0, 2.8)]:
        t = preview_from_geometry(e_y, e_yaw, kappa, 0.0, ds)
        off, head, k = estimate_path(t, ds, PreviewUse(fit=fit, points=4))
        assert off == pytest.approx(e_y, abs=1e-9 if fit == "arc" else 2e-3)
        if fit == "arc":  # exact for arcs whatever the turned angle
            assert head == pytest.approx(e_yaw, abs=1e-4)
            assert k == pytest.approx(kappa, abs=1e-4)
        elif abs(kappa) * 4 * ds < 0.3:  # polynomial fits: small angles only
            assert head == pytest.approx(e_yaw, abs=0.02)
            assert k == pytest.approx(kappa, abs=0.01)


def test_estimate_path_broadcasts():
    t = np.stack([preview_from_geometry(0.1 * i, 0.0, 0.05, 0.0, 1.0) for i in range(6)]).reshape(2, 3, 5)
    off, head, k = estimate_path(t, np.ones((2, 3)), PreviewUse(points=4))
    assert off.shape == head.shape == k.shape == (2, 3)
    np.testing.assert_allclose(k, 0.05, atol=1e-6)


def test_estimate_path_chooses_points_by_speed():
    # the path turns harder further ahead: the fit over fewer points sees less curvature
    def kappa(s):
        return 0.02 * s
    speeds = np.array([2.0, 4.5, 6.5])
    auto = PreviewUse()
    for ds, expected in ((0.4 * speeds, [3, 3, 3]), (np.full(3, 2.0), [2, 3, 4])):
        t = np.stack([preview_from_geometry(0.0, 0.0, kappa, 0.0, d) for d in ds])
        got = estimate_path(t, ds, auto, speed=speeds)
        for j, m in enumerate(expected):
            fixed = estimate_path(t[j], ds[j], PreviewUse(points=m), speed=speeds[j])
            np.testing.assert_allclose([g[j] for g in got], fixed)
    with pytest.raises(ValueError, match="pass speed"):
        estimate_path(t, ds, auto)
    with pytest.raises(ValueError, match="horizon"):
        PreviewUse(horizon=0.0)


@pytest.mark.parametrize("name", sorted(SETTINGS))
def test_controller_reads_every_settings_layout(name, models):
    c = LQRController(name, models=models)
    assert c.settings == name and c.feature_names == feature_names(name)
    obs = np.zeros(len(c.feature_names))
    f = c.feature_names.index
    if "theta_F_rate" in c.feature_names:
        obs[f("theta_F_rate")] = 4.0 / 0.35
    else:  # rel observes the speed itself (m/s)
        obs[f("speed")] = 4.0
    obs[f("roll")], obs[f("steer")], obs[f("roll_rate")], obs[f("steer_rate")] = 0.01, -0.02, 0.03, -0.04
    ds = c.preview_spacing(4.0)
    t = preview_from_geometry(-0.2, 0.03, 0.0, 0.0, float(ds))
    for i in range(5):
        obs[f(f"t_P{i}")] = t[i]
    speed, x, kappa = c.state_and_curvature(obs)
    assert speed == pytest.approx(4.0, abs=0.01)  # upright-equivalent speed, nearly upright
    np.testing.assert_allclose(x, [-0.2, 0.03, 0.01, -0.02, 0.03, -0.04], atol=1e-6)
    assert kappa == pytest.approx(0.0, abs=1e-6)
    assert ds == pytest.approx(2.0 if name == "alt2" else 1.6)
    u = c(obs)
    K, _, _ = c.schedule.interpolate(speed)
    assert u == pytest.approx(-K @ x)


def test_controller_batches_and_clips(controller):
    obs = np.zeros((3, 2, 16))
    obs[..., controller.feature_names.index("theta_F_rate")] = 4.0 / 0.35
    obs[0, 0, controller.feature_names.index("roll")] = 3.0  # absurd roll: saturates
    u = controller(obs.astype(np.float32))
    assert u.shape == (3, 2)
    assert np.abs(u[0, 0]) == pytest.approx(np.radians(70.0))
    assert np.all(u[1:] == 0.0)


def test_factories():
    c = load_lqr("alt1", models=benchmark_model(SPEEDS, signs=BENCHMARK_TO_SIM_SIGNS))
    assert c.settings == "alt1" and len(c.feature_names) == 15


# ---------------------------------------------------------------- closed loop on the stand-in
@pytest.mark.parametrize("speed", [2.0, 4.5, 7.0])
def test_stand_in_rejects_roll_rate_on_straight(controller, models, speed):
    r = ride_linear(controller, models, speed, curvature=0.0, x0=[0, 0, 0, 0, 0.05, 0], steps=300)
    assert np.abs(r.x[-1]).max() < 1e-3
    assert np.abs(r.x[:, 0]).max() < 0.2


@pytest.mark.parametrize("speed", [2.0, 4.5, 7.0])
def test_feedforward_removes_steady_arc_error(models, speed):
    with_ff = LQRController("prop", models=models, speed_estimate="measured")
    without = LQRController("prop", models=models, preview={"feedforward": False}, speed_estimate="measured")
    k = 1 / 12.0
    r1 = ride_linear(with_ff, models, speed, curvature=k, steps=800)
    r0 = ride_linear(without, models, speed, curvature=k, steps=800)
    assert abs(r1.x[-1, 0]) < 0.01
    assert abs(r0.x[-1, 0]) > 10 * abs(r1.x[-1, 0])
    assert r1.x[-1, 2] < 0  # leaning into the left turn


def test_pickles(controller):
    import pickle

    back = pickle.loads(pickle.dumps(controller))
    obs = np.zeros(16)
    obs[controller.feature_names.index("theta_F_rate")] = 4.0 / 0.35
    obs[controller.feature_names.index("roll")] = 0.02
    assert back(obs) == pytest.approx(controller(obs))


def test_load_policy_serves_the_baseline():
    policies = pytest.importorskip("whipple_rl.evaluation.policies")
    p = policies.load_policy("lqr", settings="alt2")
    assert isinstance(p, LQRController) and p.settings == "alt2"
    assert p.feature_names == feature_names("alt2")
    p = policies.load_policy("lqr")
    assert p.settings == "prop"


def test_energy_speed_undoes_lean_and_matches_constants():
    from whipple_rl.control.lqr import COM_HEIGHT, FRONT_WHEEL_RADIUS, STEER_AXIS_TILT, WHEELBASE, energy_speed

    # upright and straight: the measured speed itself
    assert energy_speed(5.0, 0.0, 0.0) == pytest.approx(5.0)
    # leaning lowers the centre of mass: the upright-equivalent speed is lower than the measured one
    assert energy_speed(5.0, 0.3, 0.0) < 5.0
    # turning right (steer < 0) leaning right (roll > 0): the centre of mass runs inside, slower
    assert energy_speed(5.0, 0.3, -0.1) < energy_speed(5.0, 0.3, 0.0)
    np.testing.assert_allclose(energy_speed(np.full(3, 4.0), np.zeros(3), np.zeros(3)), 4.0)
    bicycle = pytest.importorskip("whipple_rl.bicycle")
    p = bicycle.BicycleParameters()
    assert FRONT_WHEEL_RADIUS == p.r_F and WHEELBASE == p.wheelbase and STEER_AXIS_TILT == pytest.approx(p.steer_axis_tilt)
    h = (p.m_R * p.r_R + p.m_B * -p.z_B + p.m_H * -p.z_H + p.m_F * p.r_F) / (p.m_R + p.m_B + p.m_H + p.m_F)
    assert COM_HEIGHT == pytest.approx(h)


def test_schedule_uses_energy_speed(models):
    c = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0])
    obs = np.zeros(16)
    f = c.feature_names.index
    obs[f("theta_F_rate")] = 4.05 / 0.35
    obs[f("roll")] = 0.3  # measured 4.05 m/s in a lean: upright-equivalent below 4.0
    speed, _, _ = c.state_and_curvature(obs)
    assert speed < 4.0
    measured = LQRController("prop", models=models, speeds=[3.0, 3.5, 4.0], speed_estimate="measured")
    assert measured.state_and_curvature(obs)[0] == pytest.approx(4.05)
    with pytest.raises(ValueError, match="speed_estimate"):
        LQRController("prop", models=models, speed_estimate="gps")
