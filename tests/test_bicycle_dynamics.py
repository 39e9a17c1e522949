"""Dynamics of the Exudyn bicycle: linear stability, uncontrolled rides, steering drive, failures."""
import math

import numpy as np
import pytest

import exudyn as exu
from whipple_rl.bicycle import (BicycleSimulation, SimulationConfig, SteeringDrive, linearized_eigenvalues,
                                minimal_state)
from whipple_rl.bicycle.linear import capsize_speed, weave_speed

# Published benchmark matrices (Meijaard et al. 2007), used only as the reference of these tests.
M = np.array([[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]])
C1 = np.array([[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]])
K0 = np.array([[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]])
K2 = np.array([[0.0, 76.59734589573222], [0.0, 2.65431523794604]])
PUBLISHED_TABLE = {  # benchmark-bicycle.md, 4 decimals
    1: [3.5270 + 0.8077j, 3.5270 - 0.8077j, -3.1342, -7.1101],
    4: [0.4133 + 3.0791j, 0.4133 - 3.0791j, -1.4294, -12.1586],
    6: [-0.0041, -1.5264 + 5.8767j, -1.5264 - 5.8767j, -16.0854],
    8: [0.1433, -2.6935 + 8.4604j, -2.6935 - 8.4604j, -20.2794],
}


def reference_eigenvalues(v, g=9.81):
    Mi = np.linalg.inv(M)
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = -Mi @ (g * K0 + v * v * K2)
    A[2:, 2:] = -Mi @ (v * C1)
    return np.linalg.eigvals(A)


def match(computed, reference):
    """Relative error of each reference eigenvalue to its nearest computed one (one-to-one)."""
    computed = list(computed)
    errs = []
    for r in sorted(reference, key=lambda z: -abs(z)):
        k = int(np.argmin([abs(c - r) for c in computed]))
        errs.append(abs(computed.pop(k) - r) / abs(r))
    return max(errs)


@pytest.mark.parametrize("speed", [1, 2, 3, 4, 5, 6, 7, 8])
def test_eigenvalues_match_benchmark(speed):
    lam = linearized_eigenvalues(float(speed))
    assert lam.shape == (4,) and np.iscomplexobj(lam)
    assert match(lam, reference_eigenvalues(speed)) < 0.02
    if speed in PUBLISHED_TABLE:
        # against the table as printed; its 4 decimals limit the smallest one (-0.0041) to ~1 %
        assert match(lam, PUBLISHED_TABLE[speed]) < 0.02


def test_weave_and_capsize_speeds():
    vw = weave_speed(tol=2e-3)
    vc = capsize_speed(tol=2e-3)
    assert vw == pytest.approx(4.292, rel=0.01)
    assert vc == pytest.approx(6.024, rel=0.01)


def test_eigenvalues_depend_on_the_model_not_a_table():
    """A heavier rider changes the Exudyn eigenvalues (no hidden table lookup)."""
    from whipple_rl.bicycle import BicycleParameters

    heavy = BicycleParameters(m_B=120.0)
    assert match(linearized_eigenvalues(5.0, params=heavy), reference_eigenvalues(5.0)) > 0.05


def uncontrolled(gravity=9.81):
    return BicycleSimulation(config=SimulationConfig(drive=SteeringDrive(P=0.0, D=0.0), gravity=gravity))


@pytest.fixture(scope="module")
def free_sim():
    return uncontrolled()


def ride(sim, q0, seconds):
    sim.reset(q0)
    qs = [q0]
    for _ in range(int(round(seconds / sim.config.control_period))):
        res = sim.step(0.0)
        assert res.ok, res.message
        qs.append(res.q)
        if abs(res.q[3]) > math.radians(60):
            break
    return np.array(qs)


def test_self_stable_at_5_mps(free_sim):
    qs = ride(free_sim, minimal_state(speed=5.0, roll_rate=0.5), 12.0)
    assert len(qs) == 241
    peak = np.abs(qs[:40, 3]).max()
    assert peak > 0.01
    assert np.abs(qs[-20:, 3]).max() < 0.15 * peak
    assert np.abs(qs[-20:, 7]).max() < 0.05


def test_falls_at_3_mps(free_sim):
    qs = ride(free_sim, minimal_state(speed=3.0, roll_rate=0.05), 10.0)
    assert np.abs(qs[:, 3]).max() > math.radians(45)


def test_straight_upright_speed_constant(free_sim):
    qs = ride(free_sim, minimal_state(speed=5.0, yaw=0.4, x_P=2.0), 5.0)
    speeds = 0.35 * qs[:, 9]
    assert np.max(np.abs(speeds / 5.0 - 1.0)) < 1e-6
    assert np.max(np.abs(qs[:, 3:5])) < 1e-5  # Newton-tolerance noise only
    # travelled distance along the heading
    d = np.hypot(qs[-1, 0] - 2.0, qs[-1, 1])
    assert d == pytest.approx(25.0, rel=1e-6)
    assert math.atan2(qs[-1, 1], qs[-1, 0] - 2.0) == pytest.approx(0.4, abs=1e-5)


def test_steering_step_response_overshoot():
    """Appendix B: stationary bicycle, gravity off, delta_set 0 -> 70 deg, P = 9, D = 1.6."""
    sim = BicycleSimulation(config=SimulationConfig(gravity=0.0, drive=SteeringDrive(P=9.0, D=1.6)))
    sim.reset(minimal_state(speed=0.0))
    target = math.radians(70.0)
    steer = []
    for _ in range(80):  # 4 s
        res = sim.step(target)
        assert res.ok, res.message
        steer.append(res.q[4])
    steer = np.array(steer)
    overshoot = steer.max() / target - 1.0
    assert overshoot <= 0.10
    assert steer[-1] == pytest.approx(target, abs=math.radians(1.0))
    assert steer[4] > 0.5 * target  # reaches half the set value within 0.25 s
    # a much weaker damping overshoots more (the test can fail)
    weak = BicycleSimulation(config=SimulationConfig(gravity=0.0, drive=SteeringDrive(P=9.0, D=0.2)))
    weak.reset(minimal_state(speed=0.0))
    peak = max(weak.step(target).q[4] for _ in range(40))
    assert peak / target - 1.0 > 0.10


def test_drive_offset_is_the_set_angle():
    sim = BicycleSimulation()
    sim.reset(minimal_state(speed=4.0))
    sim.step(0.2)
    assert sim.mbs.GetObjectParameter(sim.drive_object, "offset") == pytest.approx(0.2)
    assert sim.mbs.GetObjectParameter(sim.drive_object, "stiffness") == 9.0
    assert sim.mbs.GetObjectParameter(sim.drive_object, "damping") == 1.6


@pytest.mark.parametrize("adaptive", [True, False])
def test_solver_is_continued_between_control_steps(adaptive):
    """20 control steps give the same result as one SolveDynamic over 1 s (re-initialising differs).

    Differences within the Newton tolerance remain (each control step starts with a fresh Jacobian),
    so this test uses a tight tolerance.
    """
    sim = BicycleSimulation(config=SimulationConfig(drive=SteeringDrive(P=0.0, D=0.0), adaptive_step=adaptive,
                                                    newton_relative_tolerance=1e-10))
    q0 = minimal_state(speed=5.0, roll=0.02, roll_rate=0.1)
    sim.reset(q0)
    for k in range(20):
        res = sim.step(0.0)
        assert res.ok and res.time == pytest.approx(0.05 * (k + 1), abs=1e-9)
    q_steps = res.q
    sim.reset(q0)
    s = exu.SimulationSettings()
    s.SetDictionary(sim.simulation_settings.GetDictionary())
    s.timeIntegration.numberOfSteps = 200
    s.timeIntegration.endTime = 1.0
    sim.mbs.SolveDynamic(s)
    sim._q = q_steps.copy()  # unwrap angles near the stepped result
    q_once = sim.minimal_from_simulation()
    continued = np.max(np.abs(q_steps - q_once))
    # re-initialising every control step (Exudyn gym style) is measurably different
    q = q0
    for _ in range(20):
        sim.reset(q)
        q = sim.step(0.0).q
    reinit = np.max(np.abs(q - q_steps))
    assert continued < 1e-8
    assert reinit > 100 * continued and reinit > 1e-6


def test_newton_failure_reported_not_raised():
    cfg = SimulationConfig(newton_max_iterations=1, adaptive_step=False, modified_newton=False,
                           newton_relative_tolerance=1e-14, newton_absolute_tolerance=1e-16)
    sim = BicycleSimulation(config=cfg)
    sim.reset(minimal_state(speed=3.0, roll=0.3))
    res = sim.step(0.1)
    assert res.ok is False and "Newton" in res.message
    again = sim.step(0.1)  # stays failed until reset
    assert again.ok is False and again.message
    sim.reset(minimal_state(speed=3.0))
    assert sim.failed is False


def test_solver_exception_and_nonfinite_state_reported():
    sim = BicycleSimulation()
    sim.reset(minimal_state(speed=4.0))

    class Exploding:
        it = sim.solver.it

        def SolveSteps(self, *args):
            raise RuntimeError("boom")

    real = sim.solver
    sim.solver = Exploding()
    res = sim.step(0.0)
    assert res.ok is False and "boom" in res.message
    sim.solver = real
    sim.reset(minimal_state(speed=4.0))
    real_read = sim._read_minimal

    def nan_read():
        q, P, Q = real_read()
        q[3] = float("nan")
        return q, P, Q

    sim._read_minimal = nan_read
    res = sim.step(0.0)
    assert res.ok is False and "non-finite" in res.message
    assert np.all(np.isfinite(res.q))  # last finite state is kept


def test_fallen_bicycle_terminates_quickly():
    """Riding on until the bicycle lies on the ground ends with ok=False or a finite state, fast."""
    import time

    sim = uncontrolled()
    sim.reset(minimal_state(speed=2.0, roll=0.3))
    t0 = time.perf_counter()
    for _ in range(200):
        res = sim.step(0.0)
        if not res.ok:
            assert res.message
            break
        assert np.all(np.isfinite(res.q))
    assert time.perf_counter() - t0 < 30.0


def controlled_ride(cfg, seconds=5.0):
    """5 m/s ride, roll perturbation, set angle = roll feedback + open-loop sequence (drive on)."""
    sim = BicycleSimulation(config=cfg)
    sim.reset(minimal_state(speed=5.0, roll=0.02, roll_rate=0.1))
    out = [np.concatenate([sim.q, sim.rear_contact])]
    for k in range(int(round(seconds / 0.05))):
        t = 0.05 * k
        u = 0.08 * math.sin(2 * math.pi * 0.4 * t) * (t < 3.0) + 0.03 * (t > 3.5)
        q = sim.q
        res = sim.step(u - 2.0 * q[3] - 0.5 * q[7])
        assert res.ok, res.message
        out.append(np.concatenate([res.q, res.rear_contact]))
    return np.array(out)


def test_step_size_accuracy_against_fine_reference():
    """The training step (0.005 s) against a 0.001 s reference over 5 s (docs/bicycle.md)."""
    ref = controlled_ride(SimulationConfig(step_size=0.001, steps_per_control=50, newton_relative_tolerance=1e-8))
    run = controlled_ride(SimulationConfig())
    d_roll = np.abs(run[:, 3] - ref[:, 3]).max()
    d_steer = np.abs(run[:, 4] - ref[:, 4]).max()
    d_pos = np.hypot(run[:, 10] - ref[:, 10], run[:, 11] - ref[:, 11]).max()
    assert np.abs(ref[:, 3]).max() > 0.02  # the ride is not trivial
    assert d_roll < 0.05 * np.abs(ref[:, 3]).max()
    assert d_steer < 0.05 * np.abs(ref[:, 4]).max()
    assert d_pos < 5e-3
    # a coarse step is clearly worse (the comparison can fail)
    coarse = controlled_ride(SimulationConfig(step_size=0.01, steps_per_control=5))
    assert np.abs(coarse[:, 4] - ref[:, 4]).max() > 2 * d_steer


def test_pd_drive_alone_does_not_balance_but_roll_feedback_does():
    """Holding delta_set = 0 with the stiff PD drive removes self-stability at 5 m/s."""
    sim = BicycleSimulation()
    qs = ride(sim, minimal_state(speed=5.0, roll_rate=0.05), 10.0)
    assert np.abs(qs[:, 3]).max() > math.radians(30)
    sim.reset(minimal_state(speed=5.0, roll_rate=0.05))
    for _ in range(200):
        q = sim.q
        res = sim.step(-2.0 * q[3] - 0.5 * q[7])  # steer into the lean (positive roll: lean right)
        assert res.ok
    assert abs(res.q[3]) < 0.01


def test_eigenvalues_at_training_step_size():
    """The discretised model used for training (default step and rho) keeps the eigenvalues within 2 %."""
    cfg = SimulationConfig()
    for v in (2.0, 5.0, 8.0):
        lam = linearized_eigenvalues(v, step_size=cfg.step_size, spectral_radius=cfg.spectral_radius)
        assert match(lam, reference_eigenvalues(v)) < 0.02


def test_reset_after_real_solver_failure_recovers_exactly():
    """A violent ride at 7 m/s with bang-bang steering from 57 deg roll ends in a Newton failure;
    after reset the simulation reproduces a fresh one exactly."""
    sim = BicycleSimulation()
    sim.reset(minimal_state(speed=7.0, roll=1.0, roll_rate=1.0))
    for i in range(100):
        res = sim.step(1.2 if i % 2 else -1.2)
        if not res.ok:
            break
    assert not res.ok and res.message and sim.failed
    q0 = minimal_state(speed=4.0, roll=0.01)
    sim.reset(q0)
    fresh = BicycleSimulation()
    fresh.reset(q0)
    for _ in range(10):
        a, b = sim.step(0.1), fresh.step(0.1)
        assert a.ok and b.ok
    assert np.array_equal(a.q, b.q) and a.time == b.time


def test_steer_set_accepts_numpy_scalars_and_one_element_arrays():
    sim = BicycleSimulation()
    sim.reset(minimal_state(speed=4.0))
    assert sim.step(np.float32(0.1)).steer_set == pytest.approx(0.1)
    assert sim.step(np.array([0.2])).steer_set == pytest.approx(0.2)
    with pytest.raises(ValueError, match="steer_set"):
        sim.step(np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="steer_set"):
        sim.step("left")
