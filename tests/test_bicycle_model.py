"""Parameters, kinematics and the minimal <-> redundant mappings of whipple_rl.bicycle."""
import dataclasses
import math

import numpy as np
import pytest

import exudyn as exu
from whipple_rl.bicycle import (STEER_SET_LIMIT, BicycleParameters, BicycleSimulation, SimulationConfig,
                                SteeringDrive, StepResult, minimal_state)
from whipple_rl.bicycle import kinematics as kin

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def sim():
    return BicycleSimulation()


def table4_state(rng, speed_range=(2.0, 7.0)):
    """Random minimal state from the reset ranges of the paper's Table 4."""
    return minimal_state(speed=rng.uniform(*speed_range), x_P=rng.uniform(-10, 10), y_P=rng.uniform(-10, 10),
                         yaw=rng.uniform(-math.pi, math.pi), roll=rng.uniform(-0.01, 0.01),
                         steer=rng.uniform(-0.01, 0.01), theta_R=rng.uniform(-math.pi, math.pi),
                         theta_F=rng.uniform(-math.pi, math.pi), roll_rate=rng.uniform(-0.05, 0.05),
                         steer_rate=rng.uniform(-0.01, 0.01))


def wide_state(rng):
    """Random state with roll up to +-45 deg and steer up to +-70 deg and large rates."""
    q = table4_state(rng, (0.0, 8.0))
    q[3] = rng.uniform(-45, 45) * DEG
    q[4] = rng.uniform(-70, 70) * DEG
    q[7] = rng.uniform(-2, 2)
    q[8] = rng.uniform(-3, 3)
    return q


# ---------------------------------------------------------------------------- parameters
def test_parameters_defaults_and_frozen():
    p = BicycleParameters()
    assert p.wheelbase == 1.02 and p.r_F == 0.35 and p.m_B == 85.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.r_R = 0.4  # type: ignore[misc]
    assert p.fork_offset == pytest.approx(0.35 * math.sin(math.pi / 10) - 0.08 * math.cos(math.pi / 10))
    assert STEER_SET_LIMIT == pytest.approx(math.radians(70.0))


@pytest.mark.parametrize("field, value", [("r_R", -0.3), ("r_F", 0.0), ("m_B", -1.0), ("m_F", 0.0),
                                          ("I_Ryy", 0.0), ("wheelbase", float("nan")),
                                          ("I_Bxz", 20.0), ("I_Hxz", 1.0), ("steer_axis_tilt", 2.0)])
def test_parameters_invalid_value_names_field(field, value):
    with pytest.raises(ValueError, match=field):
        BicycleParameters(**{field: value})


def test_config_validation():
    with pytest.raises(ValueError, match="step_size"):
        SimulationConfig(step_size=0.0)
    with pytest.raises(ValueError, match="steps_per_control"):
        SimulationConfig(steps_per_control=0)
    with pytest.raises(ValueError, match="P"):
        SteeringDrive(P=-1.0)
    with pytest.raises(ValueError, match="D"):
        SteeringDrive(D=float("inf"))
    assert SimulationConfig().control_period == pytest.approx(0.05)


# ---------------------------------------------------------------------------- kinematics
def test_upright_geometry():
    p = BicycleParameters()
    assert kin.pitch(0.0, 0.0) == pytest.approx(0.0, abs=1e-14)
    assert kin.wheelbase(0.0, 0.0) == pytest.approx(p.wheelbase, abs=1e-12)
    P, Q = kin.contact_points(0.0, 0.0, yaw=0.3, x_P=1.0, y_P=2.0)
    assert np.allclose(P, [1.0, 2.0, 0.0])
    assert np.allclose(Q, [1.0 + p.wheelbase * math.cos(0.3), 2.0 + p.wheelbase * math.sin(0.3), 0.0])
    assert kin.front_contact_direction(0.0, 0.0) == pytest.approx(0.0, abs=1e-14)


def test_pitch_solves_contact_constraint_and_is_symmetric():
    for roll, steer in [(0.3, 0.5), (-45 * DEG, 70 * DEG), (45 * DEG, -70 * DEG), (0.0, 1.0)]:
        tb = kin.pitch(roll, steer)
        p = kin.pose(0.0, roll, steer, theta_B=tb)
        assert abs(p.Q[2]) < 1e-13
        assert kin.pitch(-roll, -steer) == pytest.approx(tb, abs=1e-13)
        # the front wheel touches the ground at its lowest point: hub - Q perpendicular to the axle
        assert abs(np.dot(p.P3 - p.Q, p.R_H[:, 1])) < 1e-13
        assert np.linalg.norm(p.P3 - p.Q) == pytest.approx(0.35, abs=1e-13)


def test_front_contact_direction_differs_from_steer_and_exceeds_90_deg_at_extremes():
    # small angles: mu_1 ~ steer * cos(lambda) (kinematic steer angle of the benchmark)
    d = 0.01
    assert kin.front_contact_direction(0.0, d) == pytest.approx(d * math.cos(math.pi / 10), rel=1e-3)
    mus = [abs(kin.front_contact_direction(s * 45 * DEG, 70 * DEG)) for s in (-1, 1)]
    assert max(mus) > math.pi / 2 > min(mus)   # paper appendix B: |mu_1| slightly exceeds 90 deg
    assert max(mus) < 100 * DEG


@pytest.mark.parametrize("roll, steer", [(0.3, 0.5), (-0.6, 1.2), (45 * DEG, -70 * DEG), (-45 * DEG, 70 * DEG)])
def test_front_contact_direction_matches_simulated_contact_velocity(sim, roll, steer):
    """mu_1 from the kinematics equals the direction of the front contact velocity in Exudyn."""
    yaw = 0.7
    sim.reset(minimal_state(speed=3.0, roll=roll, steer=steer, yaw=yaw))
    v = sim.mbs.GetObjectOutput(sim.contact_front, exu.OutputVariableType.Velocity)
    mu_sim = math.atan2(v[1], v[0]) - yaw
    mu_sim = (mu_sim + math.pi) % (2 * math.pi) - math.pi
    assert kin.front_contact_direction(roll, steer) == pytest.approx(mu_sim, abs=1e-9)
    assert np.linalg.norm(v) == pytest.approx(3.0, rel=1e-9)  # |v_Q| = r_F * theta_F_rate
    # and after a short simulated motion the front contact moved in that direction
    fine = BicycleSimulation(config=SimulationConfig(step_size=1e-5, steps_per_control=1, gravity=0.0))
    q = minimal_state(speed=3.0, roll=roll, steer=steer, yaw=yaw)
    fine.reset(q)
    Q0 = fine.front_contact
    Q1 = fine.step(steer).front_contact
    mu_fd = math.atan2(Q1[1] - Q0[1], Q1[0] - Q0[0]) - yaw
    assert mu_fd == pytest.approx(kin.front_contact_direction(roll, steer), abs=1e-3)


# ---------------------------------------------------------------------------- mappings
def test_round_trip_table4_states(sim):
    rng = np.random.default_rng(1)
    for _ in range(40):
        q = table4_state(rng)
        back = sim.reset(q)
        assert np.max(np.abs(back - q)) < 1e-9
        res = sim.constraint_residuals()
        assert res["position"] < 1e-10 and res["velocity"] < 1e-10


def test_round_trip_wide_states(sim):
    rng = np.random.default_rng(2)
    for _ in range(60):
        q = wide_state(rng)
        back = sim.reset(q)
        assert np.max(np.abs(back - q)) < 1e-9, (q, back - q)
        res = sim.constraint_residuals()
        assert res["position"] < 1e-10 and res["velocity"] < 1e-10
    for roll in (-45 * DEG, 45 * DEG):
        for steer in (-70 * DEG, 70 * DEG):
            q = minimal_state(speed=5.0, roll=roll, steer=steer, roll_rate=1.0, steer_rate=-2.0)
            assert np.max(np.abs(sim.reset(q) - q)) < 1e-9


def test_reset_velocities_satisfy_no_slip_independently(sim):
    """Material velocity of each wheel at its contact point is zero (checked from node outputs)."""
    rng = np.random.default_rng(3)
    OVT = exu.OutputVariableType
    for _ in range(10):
        sim.reset(wide_state(rng))
        for wheel, contact in (("R", sim.contact_rear), ("F", sim.contact_front)):
            n = sim.nodes[wheel]
            c = np.array(sim.mbs.GetObjectOutput(contact, OVT.Position))
            x = np.array(sim.mbs.GetNodeOutput(n, OVT.Position))
            v = np.array(sim.mbs.GetNodeOutput(n, OVT.Velocity))
            w = np.array(sim.mbs.GetNodeOutput(n, OVT.AngularVelocity))
            assert abs(c[2]) < 1e-12
            assert np.linalg.norm(v + np.cross(w, c - x)) < 1e-10


def test_reset_does_not_rebuild(sim):
    mbs = sim.mbs
    n_objects = mbs.systemData.NumberOfObjects()
    sim.reset(minimal_state(speed=4.0))
    sim.step(0.1)
    sim.reset(minimal_state(speed=5.0, roll=0.01))
    assert sim.mbs is mbs and mbs.systemData.NumberOfObjects() == n_objects
    assert sim.time == 0.0 and sim.speed == pytest.approx(5.0)


def test_bad_states_raise_value_error_naming_coordinate(sim):
    q = minimal_state(speed=4.0)
    for i, name in enumerate(kin.MINIMAL_COORDINATES):
        bad = q.copy()
        bad[i] = float("nan")
        with pytest.raises(ValueError, match=name):
            sim.reset(bad)
    bad = q.copy()
    bad[3] = 1.5
    with pytest.raises(ValueError, match="roll"):
        sim.reset(bad)
    bad = q.copy()
    bad[4] = 2.0
    with pytest.raises(ValueError, match="steer"):
        sim.reset(bad)
    with pytest.raises(ValueError, match="shape"):
        sim.reset(q[:9])
    with pytest.raises(ValueError, match="roll"):
        kin.pitch(float("inf"), 0.0)
    with pytest.raises(ValueError, match="speed"):
        minimal_state(speed=float("nan"))


def test_steer_set_clipped_counted_and_nan_rejected():
    sim = BicycleSimulation()
    sim.reset(minimal_state(speed=5.0))
    before = sim.clip_count
    res = sim.step(math.radians(80.0))
    assert isinstance(res, StepResult) and res.ok
    assert res.clipped and res.steer_set == pytest.approx(STEER_SET_LIMIT)
    res = sim.step(-10.0)
    assert res.clipped and res.steer_set == pytest.approx(-STEER_SET_LIMIT)
    res = sim.step(0.5)
    assert not res.clipped and res.steer_set == 0.5
    assert sim.clip_count == before + 2
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(ValueError, match="steer_set"):
            sim.step(bad)
    assert sim.clip_count == before + 2


def test_yaw_rate_matches_rigid_motion_of_contact_points():
    """With roll and steer rates zero, PQ turns rigidly with yaw: v_Q - v_P = yaw_rate e_z x r_PQ."""
    for roll, steer, speed in [(0.0, 0.3, 4.0), (0.4, -0.8, 6.0), (-45 * DEG, 70 * DEG, 2.0)]:
        p = kin.pose(0.3, roll, steer)
        vel = kin.body_velocities(p, 0.0, 0.0, speed / 0.35)
        mu1 = kin.front_contact_direction(roll, steer) + 0.3
        r_pq = p.Q - p.P
        x_t1 = p.R_T1[:, 0]
        v_p = vel.theta_R_rate * 0.3  # rear contact speed
        v_q = speed * np.array([math.cos(mu1), math.sin(mu1), 0.0])
        assert np.allclose(v_q - v_p * x_t1, vel.yaw_rate * np.cross([0, 0, 1.0], r_pq), atol=1e-12)
        # the paper's form yaw_rate = v sin(mu_1 - yaw) / w holds with the longitudinal part of r_PQ
        assert vel.yaw_rate == pytest.approx(speed * math.sin(mu1 - 0.3) / np.dot(r_pq, x_t1), rel=1e-10)
