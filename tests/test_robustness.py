"""Robustness: the physics additions (lateral force, steering torque limit, parameter checks), the
scenario data and policy wrappers, and a tiny suite run."""
import dataclasses
import json
import math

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
