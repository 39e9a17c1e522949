"""Solver settings study for the Exudyn bicycle: speed and accuracy of each setting.

Usage: OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bicycle_solver_settings.py [--quick]

* speed: control steps per second of ``BicycleSimulation.step`` (incl. the mappings) in a
  stabilised ride at 5 m/s, best of interleaved repetitions (the machine is shared);
  Newton iterations per integration step and Jacobian evaluations per control step.
* accuracy: a 5 s controlled ride (5 m/s, roll perturbation, steering set angle
  -2 roll - 0.5 roll_rate plus an open-loop sequence; the PD drive alone with delta_set = 0 lets
  the bicycle fall) against a reference with step 0.001 s (rho_inf 0.9, full Newton, tight
  tolerances): max |d roll|, |d steer| (rad), max |d P| (m).
* drift: max relative change of the forward speed in a 60 s straight upright ride (drive off).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

import numpy as np

from whipple_rl.bicycle import BicycleSimulation, SimulationConfig, SteeringDrive, minimal_state

PERIOD = 0.05
Q0 = minimal_state(speed=5.0, roll=0.02, roll_rate=0.1)


def steer_sequence(n: int) -> np.ndarray:
    t = np.arange(n) * PERIOD
    return 0.08 * np.sin(2 * math.pi * 0.4 * t) * (t < 3.0) + 0.03 * (t > 3.5)


def controller(q: np.ndarray) -> float:
    return -2.0 * q[3] - 0.5 * q[7]


def controlled_ride(cfg: SimulationConfig, seconds: float = 5.0):
    sim = BicycleSimulation(config=cfg)
    sim.reset(Q0)
    out = [np.concatenate([sim.q, sim.rear_contact])]
    for u in steer_sequence(int(round(seconds / PERIOD))):
        r = sim.step(float(u) + controller(sim.q))
        if not r.ok:
            return None
        out.append(np.concatenate([r.q, r.rear_contact]))
    return np.array(out)


def speed_drift(cfg: SimulationConfig, seconds: float = 60.0) -> float:
    sim = BicycleSimulation(config=dataclasses.replace(cfg, drive=SteeringDrive(P=0.0, D=0.0)))
    sim.reset(minimal_state(speed=5.0, yaw=0.3))
    v0, worst = sim.speed, 0.0
    for _ in range(int(round(seconds / PERIOD))):
        if not sim.step(0.0).ok:
            return float("inf")
        worst = max(worst, abs(sim.speed / v0 - 1.0))
    return worst


def timed_episode(sim: BicycleSimulation, n: int = 40):
    sim.reset(Q0)
    it, n0, j0 = sim.solver.it, sim.solver.it.newtonStepsCount, sim.solver.it.newtonJacobiCount
    t0 = time.perf_counter()
    for _ in range(n):
        if not sim.step(controller(sim.q)).ok:
            return None
    dt = time.perf_counter() - t0
    return dt, (it.newtonStepsCount - n0) / (n * sim.config.steps_per_control), (it.newtonJacobiCount - j0) / n


def deviation(a, b) -> dict:
    if a is None or b is None:
        return {"roll": float("inf"), "steer": float("inf"), "position": float("inf")}
    return {"roll": float(np.abs(a[:, 3] - b[:, 3]).max()), "steer": float(np.abs(a[:, 4] - b[:, 4]).max()),
            "position": float(np.hypot(a[:, 10] - b[:, 10], a[:, 11] - b[:, 11]).max())}


BASE = {"spectral_radius": 0.7, "newton_relative_tolerance": 1e-8}  # starting point (measured-facts)
VARIANTS = {
    "EP rho0.7 modN rtol1e-8 (starting point)": {},
    "EP rho0.8 rtol1e-6 (chosen default)": {"spectral_radius": 0.8, "newton_relative_tolerance": 1e-6},
    "EP full Newton": {"modified_newton": False},
    "EP Jacobian every step": {"jacobian_update_per_step": True},
    "EP rtol 1e-6": {"newton_relative_tolerance": 1e-6},
    "EP rtol 1e-5": {"newton_relative_tolerance": 1e-5},
    "EP rho 0.5": {"spectral_radius": 0.5},
    "EP rho 0.8": {"spectral_radius": 0.8},
    "EP rho 0.9": {"spectral_radius": 0.9},
    "EP rho 0.9 rtol 1e-6": {"spectral_radius": 0.9, "newton_relative_tolerance": 1e-6},
    "EP rho 0.8 rtol 1e-5": {"spectral_radius": 0.8, "newton_relative_tolerance": 1e-5},
    "EP no adaptive step": {"adaptive_step": False},
    "EP step 0.01 x 5": {"step_size": 0.01, "steps_per_control": 5},
    "LG rho0.7 modN rtol1e-8": {"node_type": "RotVecLG"},
    "LG full Newton": {"node_type": "RotVecLG", "modified_newton": False},
    "LG rtol 1e-6": {"node_type": "RotVecLG", "newton_relative_tolerance": 1e-6},
    "LG rtol 1e-5": {"node_type": "RotVecLG", "newton_relative_tolerance": 1e-5},
    "LG rtol 1e-4": {"node_type": "RotVecLG", "newton_relative_tolerance": 1e-4},
    "LG rho 0.8 rtol 1e-5": {"node_type": "RotVecLG", "newton_relative_tolerance": 1e-5, "spectral_radius": 0.8},
    "LG rho 0.9 rtol 1e-5": {"node_type": "RotVecLG", "newton_relative_tolerance": 1e-5, "spectral_radius": 0.9},
}
SETTINGS = {name: {**BASE, **kw} for name, kw in VARIANTS.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--reps", type=int, default=6)
    args = ap.parse_args()
    ref_cfg = SimulationConfig(step_size=0.001, steps_per_control=50, spectral_radius=0.9, modified_newton=False,
                               newton_relative_tolerance=1e-10, newton_absolute_tolerance=1e-12)
    ref = controlled_ride(ref_cfg)
    checks = {
        "EP 0.0005": controlled_ride(dataclasses.replace(ref_cfg, step_size=0.0005, steps_per_control=100)),
        "LG 0.001": controlled_ride(dataclasses.replace(ref_cfg, node_type="RotVecLG")),
        "EP 0.001 rho 0.7": controlled_ride(dataclasses.replace(ref_cfg, spectral_radius=0.7)),
    }
    print(json.dumps({f"reference (EP 0.001 rho 0.9) vs {k}": deviation(ref, v) for k, v in checks.items()}))
    names = [n for n in SETTINGS if not args.only or n in args.only]
    sims = {n: BicycleSimulation(config=SimulationConfig(**SETTINGS[n])) for n in names}
    best = {n: float("inf") for n in names}
    counts = {}
    for _ in range(args.reps):
        for n in names:
            r = timed_episode(sims[n])
            if r is not None:
                best[n] = min(best[n], r[0])
                counts[n] = r[1:]
    for n in names:
        cfg = SimulationConfig(**SETTINGS[n])
        row = {"control_steps_per_s": round(40 / best[n], 1),
               "newton_its_per_step": counts.get(n, (None, None))[0],
               "jacobians_per_control_step": counts.get(n, (None, None))[1]}
        row.update({f"dev_{k}": v for k, v in deviation(controlled_ride(cfg), ref).items()})
        row["speed_drift_60s"] = speed_drift(cfg, 10.0 if args.quick else 60.0)
        print(json.dumps({n: row}), flush=True)


if __name__ == "__main__":
    main()
