"""Robustness: the physics additions (lateral force, steering torque limit, parameter checks), the
scenario data and policy wrappers, and a tiny suite run."""
import dataclasses
import json
import math
import sys

import numpy as np
import pytest

from whipple_rl.bicycle import BicycleParameters, BicycleSimulation, SimulationConfig, SteeringDrive, minimal_state


# ---------------------------------------------------------------------------- physics
def _ride_sim(config=None, steps=12, steer=0.0, push=None):
    sim = BicycleSimulation(config=config)
    sim.reset(minimal_state(speed=5.0))
    qs = []
    for k in range(steps):
        if push is not None:
            sim.set_lateral_force(push if 2 <= k < 6 else 0.0)
        res = sim.step(steer)
        assert res.ok, res.message
        qs.append(res.q)
    return np.array(qs)


def test_lateral_force_pushes_the_bicycle_to_its_side():
    still = _ride_sim()
    left = _ride_sim(push=100.0)
    right = _ride_sim(push=-100.0)
    assert np.abs(still[:, 1]).max() < 1e-6          # upright at 5 m/s: nothing happens without a push
    assert left[-1, 1] > 1e-3 and right[-1, 1] < -1e-3   # y of P: moved to the pushed side (G: y left)
    assert left[-1, 3] < -0.01 and right[-1, 3] > 0.01   # roll: leans towards the push (roll > 0 leans right)
    np.testing.assert_allclose(left[:, 1], -right[:, 1], atol=1e-6)   # mirror symmetric


def test_lateral_force_is_cleared_by_reset_and_checked():
    sim = BicycleSimulation()
    sim.set_lateral_force(50.0)
    assert sim.lateral_force == 50.0
    sim.reset(minimal_state(speed=5.0))
    assert sim.lateral_force == 0.0
    for bad in (float("nan"), "x"):
        with pytest.raises(ValueError, match="force"):
            sim.set_lateral_force(bad)


def test_torque_limit_far_away_changes_nothing_and_a_small_one_slows_the_steering():
    free = _ride_sim(steer=0.1, steps=6)
    unreached = _ride_sim(SimulationConfig(drive=SteeringDrive(torque_limit=1e6)), steer=0.1, steps=6)
    weak = _ride_sim(SimulationConfig(drive=SteeringDrive(torque_limit=0.2)), steer=0.1, steps=6)
    np.testing.assert_allclose(unreached, free, atol=1e-7)
    assert weak[-1, 4] < 0.6 * free[-1, 4]           # steer angle lags behind with 0.2 N m


@pytest.mark.parametrize("kwargs, field", [
    ({"m_B": -80.0}, "m_B"), ({"trail": 0.0}, "trail"), ({"trail": -0.02}, "trail"),
    ({"r_F": 0.0}, "r_F"), ({"r_R": -0.3}, "r_R"), ({"I_Bxx": -1.0}, "I_Bxx"),
])
def test_invalid_bicycle_parameters(kwargs, field):
    with pytest.raises(ValueError, match=field):
        BicycleParameters(**kwargs)


def test_torque_limit_must_be_positive():
    with pytest.raises(ValueError, match="torque_limit"):
        SteeringDrive(torque_limit=0.0)


# ---------------------------------------------------------------------------- scenarios and wrappers
from whipple_rl.evaluation import robustness as rb  # noqa: E402
from whipple_rl.evaluation.scenarios import (ActionDelay, BicycleChange, DriveChange, LateralPushes,  # noqa: E402
                                             ObservationNoise, Push, Scenario, StartChange, heavier_rider,
                                             sensor_std)


class EchoPolicy:
    """Returns the observation's first entry; counts its calls."""

    settings = "prop"
    feature_names = ["x_P", "roll", "t_P0"]

    def __init__(self):
        self.calls = 0

    def __call__(self, obs):
        self.calls += 1
        return np.asarray(obs, dtype=float)[..., :1]


def test_noise_wrapper_perturbs_what_the_policy_sees_with_the_stated_std():
    noise = ObservationNoise(std={"roll": 0.01, "t_P0": 0.1})
    wrapped = noise.wrap(EchoPolicy(), np.random.default_rng(0))
    seen = []
    wrapped.policy = lambda o: seen.append(np.array(o)) or np.zeros(1)
    for _ in range(4000):
        wrapped(np.zeros(3, dtype=np.float32))
    seen = np.array(seen)
    np.testing.assert_allclose(seen.std(axis=0), [0.0, 0.01, 0.1], rtol=0.05, atol=1e-9)
    assert wrapped.feature_names == EchoPolicy.feature_names and wrapped.settings == "prop"


def test_noise_scale_uses_the_sensor_table_and_unknown_names_are_rejected():
    std = ObservationNoise(scale=2.0).stds(["x_P", "roll", "t_P3", "something_else"])
    np.testing.assert_allclose(std, [2 * sensor_std("x_P"), 2 * sensor_std("roll"), 2 * 0.05, 0.0])
    with pytest.raises(ValueError, match="yaw_rate.*x_P, roll, t_P0"):
        ObservationNoise(std={"yaw_rate": 0.1}).wrap(EchoPolicy(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="scale"):
        ObservationNoise(scale=-1.0)
    with pytest.raises(ValueError, match="std"):
        ObservationNoise(std={"roll": -0.1})


def test_delay_wrapper_returns_the_action_of_k_steps_before():
    wrapped = ActionDelay(2).wrap(EchoPolicy())
    out = [float(wrapped(np.array([v, 0.0, 0.0], dtype=np.float32))[0]) for v in (1.0, 2.0, 3.0, 4.0)]
    assert out == [0.0, 0.0, 1.0, 2.0]
    assert ActionDelay(0).wrap(p := EchoPolicy()) is p
    with pytest.raises(ValueError, match="steps"):
        ActionDelay(1.5)


def test_push_schedule_sets_the_force_on_the_simulation_at_its_steps():
    class FakeSim:
        forces = []

        def set_lateral_force(self, f):
            self.forces.append(f)

    sim = FakeSim()
    sc = Scenario((LateralPushes((Push(time=0.1, force=50.0, duration=0.1), Push(time=0.3, force=-20.0))),))
    wrapped = sc.wrap_policy(EchoPolicy(), sim=sim, control_period=0.05)
    for _ in range(12):
        wrapped(np.zeros(3, dtype=np.float32))
    assert sim.forces == [0.0, 0.0, 50.0, 50.0, 0.0, 0.0, -20.0, -20.0, -20.0, -20.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="sim"):
        sc.wrap_policy(EchoPolicy())


def test_scenarios_compose():
    both = rb.family_scenario("noise", 2) + Scenario((heavier_rider(1.5),), name="heavy")
    assert both.name == "noise x2 + heavy"
    assert both.params.m_B == pytest.approx(1.5 * 85.0) and both.params.I_Bxx == pytest.approx(1.5 * 9.2)
    drive = (Scenario((DriveChange(p_factor=0.5, torque_limit=3.0),)) + Scenario((DriveChange(d_factor=0.5,
                                                                                               torque_limit=2.0),)))
    assert (drive.config.drive.P, drive.config.drive.D, drive.config.drive.torque_limit) == (4.5, 0.8, 2.0)
    policy = (rb.family_scenario("noise", 1) + rb.family_scenario("delay", 1)).wrap_policy(EchoPolicy())
    assert type(policy).__name__ == "DelayedActionPolicy" and type(policy.policy).__name__ == "NoisyObservationPolicy"
    measured = Scenario((BicycleChange(base="batavus_browser"), BicycleChange(values={"trail": 0.1})))
    assert measured.params.wheelbase == pytest.approx(1.121) and measured.params.trail == 0.1
    with pytest.raises(ValueError, match="first bicycle change"):
        Scenario((heavier_rider(1.1), BicycleChange(base="bianchi_pista")))
    with pytest.raises(ValueError, match="at most one StartChange"):
        Scenario((StartChange(curve_radius=10.0), StartChange(speeds=(3.0,))))
    hash(both)   # plain frozen data


@pytest.mark.parametrize("change, field", [
    (lambda: BicycleChange(values={"m_B": -10.0}), "m_B"),
    (lambda: BicycleChange(values={"trail": -0.01}), "trail"),
    (lambda: BicycleChange(factors={"r_F": 0.0}), "r_F"),
    (lambda: BicycleChange(values={"mass": 10.0}), "mass"),
    (lambda: BicycleChange(base="penny_farthing"), "base"),
    (lambda: DriveChange(p_factor=0.0), "p_factor"),
    (lambda: StartChange(curve_radius=-5.0), "curve_radius"),
    (lambda: StartChange(speeds=(12.0,)), "speed"),
])
def test_invalid_scenarios_fail_when_made(change, field):
    with pytest.raises(ValueError, match=field):
        change()


def test_family_severities_are_checked_and_every_ladder_builds():
    for fam in rb.FAMILIES.values():
        assert len(fam.levels) >= 3 and len(fam.quick) == 3 and set(fam.quick) <= set(fam.levels)
        for s in fam.levels:
            assert isinstance(fam.scenario(s), Scenario)
    for family, severity in [("noise", -1.0), ("noise", 1e3), ("delay", 2.5), ("delay", 21), ("actuator", 0.5),
                             ("bicycle", 0), ("bicycle", len(rb.BICYCLE_LADDER) + 1), ("push", -5.0),
                             ("start", 9), ("noise", float("nan"))]:
        with pytest.raises(ValueError, match=family):
            rb.family_scenario(family, severity)
    with pytest.raises(ValueError, match="unknown family"):
        rb.family_scenario("wind", 1)


def test_bad_input_fails_before_any_ride(monkeypatch):
    def no_ride(job):
        raise AssertionError("a ride was started")

    monkeypatch.setattr(rb, "run_job", no_ride)
    with pytest.raises(ValueError, match="unknown family"):
        rb.run_suite(["lqr"], families=["noise", "wind"], workers=1, progress=False)
    with pytest.raises(ValueError, match="must be a Scenario"):
        rb.run_suite(["lqr"], families=[], scenarios={"mine": ["heavy"]}, workers=1, progress=False)
    with pytest.raises(ValueError, match="unknown policy"):
        rb.run_suite(["no-such-policy"], families=["noise"], quick=True, workers=1, progress=False)


def test_measured_bicycles_are_valid_and_differ_from_the_benchmark():
    from whipple_rl.evaluation.scenarios import MEASURED_BICYCLES

    for name, values in MEASURED_BICYCLES.items():
        p = BicycleParameters(**values)
        assert p != BicycleParameters() and 60.0 < p.m_B < 90.0 and 0.9 < p.wheelbase < 1.2


def test_summarise_counts_failure_kinds_and_ignores_failed_rides_in_the_distances():
    rides = [dict(family="noise", level=1, severity=1.0, level_label="1", scenario="n", policy="a", failed=f,
                  failure_kind=k, mean_distance=m, max_distance=x, ride_time_s=1.0)
             for f, k, m, x in [(False, "", 0.1, 0.3), (False, "", 0.3, 0.5), (True, "roll", 2.0, 3.0),
                                (True, "solver", float("nan"), float("nan"))]]
    (row,) = rb.summarise(rides)
    assert (row["rides"], row["failed"]) == (4, 2)
    assert row["failures"] == {"roll": 1, "distance": 0, "solver": 1, "policy": 0}
    assert row["mean_distance"] == pytest.approx(0.2) and row["max_distance"] == pytest.approx(0.5)


# ---------------------------------------------------------------------------- a tiny suite
from whipple_rl.evaluation.simple_policy import SteerIntoLeanPolicy  # noqa: E402
from whipple_rl.paths import Line, Path  # noqa: E402


def _tiny_plan(duration=0.5):
    return rb.RidePlan(benchmark_speeds=(4.5,), benchmark_duration=duration, path=Path.from_elements([Line(40.0)]),
                       path_name="line")


def test_tiny_suite_runs_every_family_with_one_ride_per_level(tmp_path):
    record = rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], quick=True, plan=_tiny_plan(), workers=1,
                          progress=False)
    rows = record["results"]
    assert [r["family"] for r in rows][:1] == ["nominal"]
    assert {r["family"] for r in rows} == {"nominal", *rb.FAMILIES}
    for r in rows:
        assert set(r) >= {"family", "level", "policy", "rides", "failed", "mean_distance", "max_distance", "failures"}
        assert r["failed"] == sum(r["failures"].values())
        expected = 2 if r["family"] == "start" and r["level"] >= 2 else 1   # 1.5 and 8 m/s
        assert r["rides"] == expected, r
    nominal = rows[0]
    assert nominal["failed"] == 0 and 0.0 <= nominal["mean_distance"] < 0.5
    rides = record["rides"]
    assert all(r["steps"] > 0 for r in rides)
    # the nominal ride on a straight line at 4.5 m/s goes straight ahead; noise x8 makes the policy steer
    noisy = next(r for r in rides if r["family"] == "noise" and r["level"] == 3)
    assert noisy["mean_distance"] != nominal["mean_distance"]
    json.dumps(record["results"])   # JSON-ready
    for metric in ("failure_rate", "mean_distance"):
        assert rb.plot_suite(rows, tmp_path / f"{metric}.png", metric).stat().st_size > 1000


def test_a_ride_the_simulation_cannot_continue_is_a_solver_failure(monkeypatch):
    from whipple_rl.bicycle import simulation

    real_step = simulation.BicycleSimulation.step

    def failing_step(self, steer_set):
        res = real_step(self, steer_set)
        if self.lateral_force != 0.0:   # the pushes make the solver give up
            self.failed = True
            return dataclasses.replace(res, ok=False, message="Newton iteration failed (test)")
        return res

    monkeypatch.setattr(simulation.BicycleSimulation, "step", failing_step)
    pushed = [Scenario((LateralPushes((Push(time=0.2, force=f),)),), name=f"push {f}") for f in (20.0, -20.0)]
    record = rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=[], scenarios={"pushed": pushed},
                          plan=_tiny_plan(), workers=1, progress=False)
    push_rows = [r for r in record["results"] if r["family"] == "pushed"]
    assert len(push_rows) == 2 and all(r["failures"]["solver"] == r["rides"] == r["failed"] for r in push_rows)
    assert record["results"][0]["failed"] == 0   # nominal: no push, no failure

    def broken_env(settings, scenario):
        raise RuntimeError("exudyn could not initialise the system (test)")

    monkeypatch.setattr(rb, "_env", broken_env)
    record = rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=[], plan=_tiny_plan(), workers=1,
                          progress=False)
    (row,) = record["results"]
    assert row["failures"]["solver"] == 1 and "could not initialise" in record["rides"][0]["message"]


def test_without_a_bar_the_suite_prints_status_lines(capsys):
    rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=[], plan=_tiny_plan(), workers=1,
                 progress=False, status_every_s=0.0)
    captured = capsys.readouterr()
    assert "robustness:" not in captured.out          # stdout stays for --json
    lines = [line for line in captured.err.splitlines() if line.startswith("robustness:")]
    assert lines and lines[-1].startswith("robustness: 1/1 rides") and "lean nominal" in lines[-1]
    rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=[], plan=_tiny_plan(), workers=1,
                 progress=False, status_every_s=None)
    assert "robustness:" not in capsys.readouterr().err


def test_user_scenarios_ride_beside_the_families():
    mine = [Scenario((ObservationNoise(std={"roll": 0.02}), heavier_rider(1.2)), name="noisy heavy")]
    record = rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=[], scenarios={"mine": mine},
                          plan=_tiny_plan(), workers=1, progress=False)
    assert [(r["family"], r["scenario"]) for r in record["results"]] == [("nominal", "nominal"), ("mine", "noisy heavy")]


def test_cli_robustness_writes_json_and_figures(tmp_path, capsys):
    from whipple_rl.cli import main

    path_file = tmp_path / "line.json"
    path_file.write_text(json.dumps({"elements": [{"type": "line", "length": 12.0}]}))
    out = tmp_path / "rob"
    code = main(["robustness", "--policy", "lqr", "--quick", "--families", "delay", "--path", str(path_file),
                 "--speeds", "4", "--workers", "1", "--no-progress", "--json", "--out", str(out)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert [r["family"] for r in printed["results"]] == ["nominal", "delay", "delay", "delay"]
    record = json.loads((out / "robustness.json").read_text())
    assert record["plan"]["path"] == "line.json" and record["rides"][0]["path"] == "line.json"
    assert (out / "robustness_failure_rate.png").is_file() and (out / "robustness_mean_distance.png").is_file()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"elements": [{"type": "arc", "radius": 0.0, "angle": 1.0}]}))
    assert main(["robustness", "--policy", "lqr", "--quick", "--path", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "elements[0]" in capsys.readouterr().err and not (tmp_path / "x").exists()
    assert main(["robustness", "--policy", "lqr", "--families", "wind", "--out", str(tmp_path / "y")]) == 2
    assert "unknown family" in capsys.readouterr().err


# ---------------------------------------------------------------------------- the journal: stop and resume
def _counting_run_job(monkeypatch):
    ridden = []
    real = rb.run_job

    def run_job(job):
        ridden.append((job.label, job.family, job.level))
        return real(job)

    monkeypatch.setattr(rb, "run_job", run_job)
    return ridden


def _same_rides(a, b):
    keep = ("policy", "family", "level", "path", "speed", "failed", "failure_kind", "mean_distance", "steps")
    return [{k: r[k] for k in keep} for r in a] == [{k: r[k] for k in keep} for r in b]


def test_the_journal_keeps_each_ride_and_resume_rides_only_the_missing_ones(tmp_path, monkeypatch):
    journal = tmp_path / "rides.jsonl"
    kw = dict(labels=["lean"], families=["delay"], quick=True, plan=_tiny_plan(), workers=1, progress=False)
    full = rb.run_suite([SteerIntoLeanPolicy()], journal=journal, **kw)
    lines = journal.read_text().splitlines()
    assert len(lines) == len(full["rides"]) == 4 and full["reused_rides"] == 0
    assert len(rb.read_journal(journal)) == 4
    # a stop after two rides, the third cut off while it was written
    journal.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])
    ridden = _counting_run_job(monkeypatch)
    again = rb.run_suite([SteerIntoLeanPolicy()], journal=journal, resume=True, **kw)
    assert again["reused_rides"] == 2 and len(ridden) == 2 and _same_rides(again["rides"], full["rides"])
    assert len(rb.read_journal(journal)) == 4
    # a policy added later rides alone
    ridden.clear()
    both = rb.run_suite([SteerIntoLeanPolicy(), SteerIntoLeanPolicy(k_roll=-2.5)], journal=journal, resume=True,
                        **{**kw, "labels": ["lean", "lean2"]})
    assert both["reused_rides"] == 4 and {r[0] for r in ridden} == {"lean2"} and len(ridden) == 4
    # the full ladder (1, 2, 3, 4 steps) on the same plan shares the nominal ride and levels 1 and 2 with
    # the quick one (1, 2, 4): only levels 3 (3 steps) and 4 ride; another seed rides everything again
    ridden.clear()
    rb.run_suite([SteerIntoLeanPolicy()], journal=journal, resume=True, **{**kw, "quick": False})
    assert ridden == [("lean", "delay", 3), ("lean", "delay", 4)]
    ridden.clear()
    rb.run_suite([SteerIntoLeanPolicy()], journal=journal, resume=True,
                 **{**kw, "plan": dataclasses.replace(_tiny_plan(), seed=1)})
    assert len(ridden) == 4
    # without resume the journal starts afresh
    ridden.clear()
    rb.run_suite([SteerIntoLeanPolicy()], journal=journal, **kw)
    assert len(ridden) == 4 and len(journal.read_text().splitlines()) == 4


def test_a_stopped_suite_keeps_the_rides_it_finished(tmp_path, monkeypatch):
    journal = tmp_path / "rides.jsonl"
    real = rb.run_job
    calls = []

    def stopped_at_the_third(job):
        calls.append(job)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(rb, "run_job", stopped_at_the_third)
    with pytest.raises(KeyboardInterrupt):
        rb.run_suite([SteerIntoLeanPolicy()], labels=["lean"], families=["delay"], quick=True, plan=_tiny_plan(),
                     workers=1, progress=False, journal=journal)
    assert len(rb.read_journal(journal)) == 2


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_cli_sigterm_stops_the_workers_keeps_the_rides_and_resume_finishes(tmp_path, session_processes):
    import os
    import signal
    import subprocess
    import time

    path_file = tmp_path / "line.json"
    path_file.write_text(json.dumps({"elements": [{"type": "line", "length": 60.0}]}))
    out = tmp_path / "rob"
    cmd = [sys.executable, "-m", "whipple_rl.cli", "robustness", "--policy", "lqr", "--quick", "--families",
           "delay,noise,actuator", "--path", str(path_file), "--speeds", "4", "--workers", "2", "--no-progress",
           "--no-figures", "--out", str(out)]
    journal = out / rb.JOURNAL_NAME
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (journal.is_file() and journal.read_text().count("\n") >= 1):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    kept = len(rb.read_journal(journal))
    assert 1 <= kept < 10 and f"stopped: {kept} rides are kept" in err
    time.sleep(0.5)
    assert session_processes(proc.pid) == []      # no worker left behind
    done = subprocess.run(cmd + ["--resume"], stderr=subprocess.PIPE, text=True, timeout=300,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stderr
    assert f"10 rides, {kept} of them from {rb.JOURNAL_NAME}" in done.stderr
    record = json.loads((out / "robustness.json").read_text())
    assert len(record["rides"]) == 10 and record["reused_rides"] == kept
