"""Benchmark section of ``whipple-rl bench``: stepping and reset throughput of the bicycle model.

* ``control_steps_per_s``: ``BicycleSimulation.step`` (one 0.05 s control step, incl. setting the
  drive offset, continuing the solver and mapping the result to minimal coordinates) at 5 m/s;
* ``raw_solver_control_steps_per_s``: Exudyn's ``SolveDynamic`` of the same system over the same
  trajectory (same initial state, same number of integration steps, constant set angle), same run;
* ``overhead_ratio`` = the first / the second (1.0: no overhead);
* ``resets_per_s``: ``BicycleSimulation.reset`` from random Table-4 states (mapping + solver
  re-initialisation).
Repetitions are interleaved and the best time of each is used (the machine may be shared).
"""
from __future__ import annotations

import math
import time

import numpy as np

EPISODE_STEPS = 40   #: control steps per ``control_steps_per_s`` episode (2 s): stays near upright


def episode_state(speed: float = 5.0) -> np.ndarray:
    """The minimal state the ``control_steps_per_s`` episodes start from: upright but for a small
    roll (0.002 rad) and roll rate (0.01 rad/s), at ``speed`` (m/s)."""
    from .kinematics import minimal_state

    return minimal_state(speed=speed, roll=0.002, roll_rate=0.01)


def run(quick: bool = False, context: dict | None = None) -> dict:
    """Measure the bicycle section; returns a flat dict of numbers."""
    import exudyn as exu

    from .kinematics import minimal_state
    from .simulation import BicycleSimulation

    sim = BicycleSimulation()
    n_ctrl = EPISODE_STEPS
    reps = 3 if quick else 9
    q0 = episode_state()
    settings = exu.SimulationSettings()
    settings.SetDictionary(sim.simulation_settings.GetDictionary())
    settings.timeIntegration.numberOfSteps = n_ctrl * sim.config.steps_per_control
    settings.timeIntegration.endTime = n_ctrl * sim.config.control_period

    best_step = best_raw = math.inf
    mismatch = 0.0
    for _ in range(reps):
        sim.reset(q0)
        t0 = time.perf_counter()
        for _ in range(n_ctrl):
            res = sim.step(0.0)
        best_step = min(best_step, time.perf_counter() - t0)
        q_step = res.q
        sim.reset(q0)
        t0 = time.perf_counter()
        sim.mbs.SolveDynamic(settings)
        best_raw = min(best_raw, time.perf_counter() - t0)
        sim._q = q_step.copy()       # unwrap angles against the stepped result
        mismatch = max(mismatch, float(np.max(np.abs(sim.minimal_from_simulation() - q_step))))

    rng = np.random.default_rng(0)
    states = [minimal_state(speed=rng.uniform(2.0, 7.0), x_P=rng.uniform(-10, 10), y_P=rng.uniform(-10, 10),
                            yaw=rng.uniform(-math.pi, math.pi), roll=rng.uniform(-0.01, 0.01),
                            steer=rng.uniform(-0.01, 0.01), theta_R=rng.uniform(-math.pi, math.pi),
                            theta_F=rng.uniform(-math.pi, math.pi), roll_rate=rng.uniform(-0.05, 0.05),
                            steer_rate=rng.uniform(-0.01, 0.01)) for _ in range(50 if quick else 200)]
    best_reset = math.inf
    for _ in range(2 if quick else 3):
        t0 = time.perf_counter()
        for q in states:
            sim.reset(q)
        best_reset = min(best_reset, time.perf_counter() - t0)

    steps = n_ctrl / best_step
    raw = n_ctrl / best_raw
    return {
        "control_steps_per_s": steps,
        "raw_solver_control_steps_per_s": raw,
        "overhead_ratio": steps / raw,
        "resets_per_s": len(states) / best_reset,
        "bicycle_step_vs_raw_max_state_difference": mismatch,
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run()))
