"""The path-relative setting rel: its observation, invariance under a moved and turned ride, the
LQR and the trainer on it, the Gymnasium adapter, and the layout check between policies and envs."""
import json
import math

import numpy as np
import pytest
import torch

from whipple_rl.bicycle import SimulationConfig, minimal_state
from whipple_rl.control import load_lqr
from whipple_rl.envs import make_env
from whipple_rl.paths import Arc, LaneChange, Line, Path
from whipple_rl.settings import feature_names, mirror_signs

#: a path with a line, both turns and a lane change within the first ~8 s at 4.5 m/s
ELEMENTS = (Line(6.0), Arc(12.0, 0.8), LaneChange(14.0, 2.5), Arc(-10.0, 0.9), Line(40.0))
SPEED = 4.5     # m/s
STEPS = 150     # control steps (7.5 s)
#: the move: rotate the ground plane by ANGLE about the origin, then translate by SHIFT (m)
ANGLE, SHIFT = 0.7, np.array([10.0, -5.0])
#: a tight Newton tolerance: the default relative tolerance (1e-6) alone makes the simulation of a
#: moved copy differ by up to ~1e-4 rad/s in the steer rate (the positions change the residual's scale)
TIGHT = SimulationConfig(newton_relative_tolerance=1e-10)


def moved(xy):
    c, s = math.cos(ANGLE), math.sin(ANGLE)
    return np.array([c * xy[0] - s * xy[1], s * xy[0] + c * xy[1]]) + SHIFT


def initial_state(path, wheels=(0.3, -1.2)):
    """Off the path's start by 0.3 m to the left, heading 0.05 rad off, leaning and steering a little."""
    h = path.start_heading
    x, y = path.start + 0.3 * np.array([-math.sin(h), math.cos(h)])
    return minimal_state(speed=SPEED, x_P=x, y_P=y, yaw=h + 0.05, roll=0.02, steer=-0.01, roll_rate=0.05,
                         steer_rate=0.02, theta_R=wheels[0], theta_F=wheels[1])


def lqr_ride(settings, path, q0, steps=STEPS):
    """Observations (steps+1, n_obs) and distances t0 (steps+1,) of the settings' LQR riding from q0."""
    env = make_env(settings, path=path, initial_state=q0, max_episode_steps=math.inf, config=TIGHT, seed=0)
    policy = load_lqr(settings)
    td = env.reset()
    obs, t0 = [td["observation"].numpy().copy()], [td["t0"].item()]
    for _ in range(steps):
        action = float(policy(td["observation"].numpy()))
        td = env.step(td.set("action", torch.tensor([action], dtype=torch.float32)))["next"]
        assert not td["done"].item()
        obs.append(td["observation"].numpy().copy())
        t0.append(td["t0"].item())
    env.close()
    return np.array(obs), np.array(t0)


@pytest.fixture(scope="module")
def rides():
    """LQR rides of rel and prop on the path and on its moved and turned copy (other wheel angles too)."""
    path = Path.from_elements(ELEMENTS)
    copy = Path.from_elements(ELEMENTS, start=moved(path.start), heading=path.start_heading + ANGLE)
    q0, q1 = initial_state(path), initial_state(copy, wheels=(2.0, 0.4))
    np.testing.assert_allclose(q1[:2], moved(q0[:2]))
    return {s: (lqr_ride(s, path, q0), lqr_ride(s, copy, q1)) for s in ("rel", "prop", "relcurv")}


@pytest.mark.parametrize("settings", ["rel", "relcurv"])
def test_rel_mirror_signs_hold_on_the_mirrored_ride(rides, settings):
    """The mirror image (y -> -y) of the ride is the ride of the mirrored path from the mirrored state,
    and its rel (relcurv) observations are ``obs * mirror_signs(settings)``."""
    mirrored = [Arc(-e.radius, e.angle) if isinstance(e, Arc) else LaneChange(e.length, -e.width)
                if isinstance(e, LaneChange) else e for e in ELEMENTS]
    q0 = initial_state(Path.from_elements(ELEMENTS)) * np.array([1, -1, -1, -1, -1, 1, 1, -1, -1, 1])
    obs_mirror, t0_mirror = lqr_ride(settings, Path.from_elements(mirrored), q0)
    (obs, t0), _ = rides[settings]
    np.testing.assert_allclose(obs_mirror, obs * np.array(mirror_signs(settings)), rtol=0, atol=1e-5)
    np.testing.assert_allclose(t0_mirror, t0, rtol=0, atol=1e-3)


def test_rel_ride_is_the_same_on_a_moved_and_turned_copy(rides):
    (obs, t0), (obs_m, t0_m) = rides["rel"]
    assert obs.shape == (STEPS + 1, 12)
    assert t0.max() > 0.1 and np.abs(obs[:, 5:7]).max(0).min() > 0.01   # the ride is not trivial
    np.testing.assert_allclose(obs_m, obs, rtol=0, atol=1e-5)
    np.testing.assert_allclose(t0_m, t0, rtol=0, atol=1e-3)


def test_relcurv_ride_is_the_same_on_a_moved_and_turned_copy(rides):
    """relcurv is rel plus the curvature at the five preview points: the same ride (the LQR does not read
    the curvature), the same first 12 entries, and curvature entries that a move and turn keep."""
    (obs, t0), (obs_m, t0_m) = rides["relcurv"]
    (rel_obs, rel_t0), _ = rides["rel"]
    assert obs.shape == (STEPS + 1, 17)
    np.testing.assert_allclose(obs[:, :12], rel_obs, rtol=0, atol=1e-6)
    np.testing.assert_allclose(t0, rel_t0, rtol=0, atol=1e-9)
    kappa = obs[:, 12:]
    assert kappa.max() == pytest.approx(1 / 12.0, abs=1e-6) and kappa.min() < -0.05   # both arcs seen ahead
    np.testing.assert_allclose(obs_m, obs, rtol=0, atol=1e-5)
    np.testing.assert_allclose(t0_m, t0, rtol=0, atol=1e-3)


def test_relcurv_curvature_entries():
    """kappa_Pi is the path's curvature at arc length s0 + i * v * 0.4 s (s0: the point nearest P)."""
    from torchrl.envs.utils import check_env_specs

    path = Path.from_elements(ELEMENTS)   # Line(6), Arc(12 m, left), lane change from 15.6 m, ...
    q0 = minimal_state(speed=SPEED, x_P=path.start[0], y_P=path.start[1], yaw=path.start_heading)
    env = make_env("relcurv", path=path, initial_state=q0)
    check_env_specs(env)   # kappa_P and the 17-entry observation are declared as they are written
    td = env.reset()
    ds = SPEED * 0.4   # 1.8 m: the points at 0, 1.8, 3.6, 5.4 m lie on the line, 7.2 m on the arc
    np.testing.assert_allclose(td["kappa_P"].numpy(), [0, 0, 0, 0, 1 / 12.0], atol=1e-6)
    torch.testing.assert_close(td["observation"][12:], td["kappa_P"])
    for _ in range(20):   # 1 s on: the preview points move with P
        td = env.step(td.set("action", torch.zeros(1)))["next"]
    s0 = td["path_s"].item()
    expected = path.curvature(s0 + ds * np.arange(5) * td["speed"].item() / SPEED)
    np.testing.assert_allclose(td["kappa_P"].numpy(), expected, atol=1e-6)
    env.close()


def test_prop_observation_changes_on_the_moved_copy(rides):
    (obs, t0), (obs_m, t0_m) = rides["prop"]
    np.testing.assert_allclose(t0_m, t0, rtol=0, atol=1e-3)   # the same ride (the LQR reads the preview)...
    assert np.abs(obs_m - obs).max() > 1.0                    # ... in observations that differ (x_P, y_P, yaw)
    # the rel and prop LQRs steer alike, so both settings rode the same path as closely
    np.testing.assert_allclose(rides["rel"][0][1], t0, rtol=0, atol=1e-3)


def test_rel_observation_entries():
    """heading_error and lateral_offset against the path geometry (straight path, heading 0.3 rad)."""
    h = 0.3
    path = Path.from_elements([Line(50.0)], start=(1.0, 2.0), heading=h)
    left = np.array([-math.sin(h), math.cos(h)])
    for offset, dyaw in ((0.5, 0.1), (-0.8, -0.2), (0.2, 2 * math.pi + 0.1)):
        x, y = path.start + 5.0 * np.array([math.cos(h), math.sin(h)]) + offset * left
        q0 = minimal_state(speed=4.0, x_P=x, y_P=y, yaw=h + dyaw, roll=0.01, steer=0.02, roll_rate=0.03,
                           steer_rate=0.04)
        env = make_env("rel", path=path, initial_state=q0)
        td = env.reset()
        got = dict(zip(feature_names("rel"), td["observation"].tolist()))
        assert got["lateral_offset"] == pytest.approx(offset, abs=1e-5)
        assert got["heading_error"] == pytest.approx(math.remainder(dyaw, 2 * math.pi), abs=1e-5)
        assert (got["roll"], got["steer"], got["roll_rate"], got["steer_rate"]) == pytest.approx(
            (0.01, 0.02, 0.03, 0.04), abs=1e-6)
        assert got["speed"] == pytest.approx(4.0, abs=1e-4)
        torch.testing.assert_close(td["observation"][7:], td["t_P"])
        env.close()


def test_lqr_rides_rel_on_the_linear_stand_in():
    from whipple_rl.control import benchmark_model
    from whipple_rl.control.models import BENCHMARK_TO_SIM_SIGNS
    from whipple_rl.control.standin import ride_linear

    models = benchmark_model(np.round(np.arange(3.0, 6.01, 0.5), 2), signs=BENCHMARK_TO_SIM_SIGNS)
    rides = [ride_linear(load_lqr(s, models=models, speed_estimate="measured"), models, 4.5, curvature=0.05,
                         x0=[0.3, 0.05, 0.02, 0.0, 0.0, 0.0], steps=200) for s in ("rel", "prop")]
    np.testing.assert_allclose(rides[0].u, rides[1].u, atol=1e-9)   # the same law from either layout
    assert abs(rides[0].x[-1, 0]) < 0.05


def test_wrong_layout_is_a_value_error_naming_both():
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.evaluation.policies import load_policy

    rel, prop = feature_names("rel"), feature_names("prop")
    for policy, settings, got, expected in ((load_lqr("rel"), "prop", rel, prop), (load_lqr("prop"), "rel", prop, rel)):
        with pytest.raises(ValueError) as info:
            load_policy(policy, settings=settings)
        msg = str(info.value)
        assert ", ".join(got) in msg and ", ".join(expected) in msg
    with pytest.raises(ValueError, match="lateral_offset"):
        ride(load_lqr("rel"), "benchmark", 4.0, duration=1.0, settings="prop")


@pytest.mark.parametrize("settings, n_obs", [("rel", 12), ("relcurv", 17)])
def test_gym_adapter_with_rel(settings, n_obs):
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    import whipple_rl.envs  # noqa: F401  (registers the env)
    from whipple_rl.envs.gym_adapter import ENV_ID

    env = gymnasium.make(ENV_ID, settings=settings)
    assert env.observation_space.shape == (n_obs,)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    obs2, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert obs.shape == obs2.shape == (n_obs,) and obs.dtype == np.float32
    assert 0.0 <= reward <= 1.0 and not terminated
    env.close()


def test_train_rel_on_the_stand_in_and_use_its_policy(tmp_path):
    """A short run with settings rel (stand-in env sized to rel's layout, in-process collector), then
    its policy: layout (the feature names SHAP and export use), observation scale, a ride, the layout check."""
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.evaluation.policies import load_policy
    from whipple_rl.trainers.agent import observation_scale
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import train

    res = train(standin_config(tmp_path, total_steps=400, settings="rel"))
    assert res.status == "done" and json.loads((tmp_path / "summary.json").read_text())["settings"] == "rel"
    policy = load_policy(tmp_path)
    assert policy.settings == "rel" and list(policy.feature_names) == feature_names("rel")
    scale = observation_scale("rel", 12)
    assert scale[feature_names("rel").index("speed")] == pytest.approx(0.1) and scale.count(1.0) == 11
    result = ride(policy, "benchmark", 4.0, duration=0.5)
    assert result.settings == "rel" and result.observation.shape == (11, 12)
    with pytest.raises(ValueError, match="x_P"):
        load_policy(tmp_path, settings="prop")
    curv = observation_scale("relcurv", 17)   # kappa_P in 1/m: a 10 m radius comes in as 1
    assert curv[12:] == pytest.approx([10.0] * 5) and curv[:12] == scale


def test_cli_train_accepts_rel(tmp_path):
    import argparse

    from whipple_rl.trainers.cli import add_arguments, config_from_args

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    cfg = config_from_args(parser.parse_args(["--settings", "rel", "--total-steps", "10", "--out", str(tmp_path)]))
    assert cfg.settings == "rel" and "--settings rel" in cfg.command
    with pytest.raises(ValueError, match="rel"):   # an unknown name lists the valid ones, rel among them
        config_from_args(parser.parse_args(["--settings", "relative", "--total-steps", "10", "--out", str(tmp_path)]))


@pytest.mark.slow
def test_cli_train_rel_real_env(tmp_path):
    """``whipple-rl train --settings rel`` on the bicycle: a few hundred steps, one worker."""
    from whipple_rl.cli import main
    from whipple_rl.evaluation.policies import load_policy

    out = tmp_path / "rel"
    assert main(["train", "--settings", "rel", "--total-steps", "200", "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"] == "rel" and summary["steps"] >= 200
    assert list(load_policy(out).feature_names) == feature_names("rel")


def test_relsharp_observes_and_rides_as_rel():
    """relsharp differs from rel in its reward only: same features, mirror signs, LQR and ride."""
    from whipple_rl.evaluation.rides import ride

    assert feature_names("relsharp") == feature_names("rel")
    assert mirror_signs("relsharp") == mirror_signs("rel")
    a = ride(load_lqr("rel"), "benchmark", 4.0, duration=2.0)
    b = ride(load_lqr("relsharp"), "benchmark", 4.0, duration=2.0)
    assert b.settings == "relsharp"
    np.testing.assert_allclose(b.observation, a.observation, rtol=0, atol=1e-6)
    np.testing.assert_allclose(b.t0, a.t0, rtol=0, atol=1e-9)
