"""Linear models of the Exudyn bicycle with the PD drive by finite differences of its flow map.

For each speed v the one-control-step map F_v(x, u) of :class:`whipple_rl.bicycle.BicycleSimulation`
(reset to the minimal state near upright straight running along the global x-axis, one step with
delta_set = u, read the new minimal state) is differentiated by central differences at x = 0,
u = 0 in the lateral state x = [y_P, yaw, roll, steer, roll_rate, steer_rate] (see
:mod:`whipple_rl.control.models`). Positions x_P, wheel angles and theta_F_rate = v / rF are held
at the reference; they do not enter the lateral dynamics to first order.

Regenerate the shipped cache (about a few seconds per speed) with::

    python -m whipple_rl.control.linearize            # writes whipple_rl/control/lqr_models.npz
    python -m whipple_rl.control.linearize --speeds 2 3 4 --out /tmp/models.npz
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from whipple_rl.control.models import DEFAULT_MODELS_PATH, N_STATE, LinearModels

#: the shipped speed grid (m/s): 0.25 m/s steps over 1..11 m/s. It covers the paper's range 2..7 m/s
#: and the evaluation's (0, 10] m/s down to 1 m/s, with a margin above, because the speed the
#: controller observes, rF * theta_F_rate, drifts during a ride: the unpowered bicycle speeds up
#: when it leans into a turn (its centre of mass drops) and the front wheel runs outside the rear
#: wheel in a turn (7 m/s on R = 8 m arcs: up to about 7.7 m/s observed)
DEFAULT_SPEEDS = tuple(np.round(np.arange(1.0, 11.0 + 1e-9, 0.25), 2))
#: indices in the minimal coordinates q (contracts) of the lateral state entries
Q_LATERAL = (1, 2, 3, 4, 7, 8)  # y_P, yaw, roll, steer, roll_rate, steer_rate
#: finite-difference steps per lateral state entry (m, rad, rad, rad, rad/s, rad/s) and for u (rad)
DEFAULT_EPS = (1e-4, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3)
DEFAULT_EPS_U = 1e-4


def _lateral(q: np.ndarray) -> np.ndarray:
    x = np.asarray(q, dtype=float)[list(Q_LATERAL)].copy()
    x[1] = (x[1] + np.pi) % (2 * np.pi) - np.pi  # yaw near 0
    return x


def flow_map(sim, speed: float, x: np.ndarray, u: float) -> np.ndarray:
    """One control step of ``sim`` from lateral state ``x`` at ``speed`` with delta_set ``u``."""
    from whipple_rl.bicycle import minimal_state

    q = np.asarray(minimal_state(speed=float(speed)), dtype=float).copy()
    for k, i in enumerate(Q_LATERAL):
        q[i] += float(x[k])
    sim.reset(q)
    res = sim.step(float(u))
    if not res.ok:
        raise RuntimeError(f"simulation step failed at {speed} m/s from x={x}: {res.message}")
    return _lateral(res.q)


def linearize_simulation(speeds=DEFAULT_SPEEDS, sim=None, eps=DEFAULT_EPS, eps_u: float = DEFAULT_EPS_U,
                         verbose: bool = False) -> LinearModels:
    """Finite-difference :class:`LinearModels` of the Exudyn bicycle with its PD drive.

    speeds: m/s. sim: a BicycleSimulation (default: benchmark parameters, default config).
    eps: central-difference steps per lateral state entry; eps_u: step of delta_set (rad).
    """
    from whipple_rl.bicycle import BicycleParameters, BicycleSimulation, SimulationConfig

    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if np.any(~(speeds > 0)):
        raise ValueError(f"speeds must be > 0 m/s, got {speeds}")
    if sim is None:
        sim = BicycleSimulation(BicycleParameters(), SimulationConfig())
    eps = np.asarray(eps, dtype=float)
    if eps.shape != (N_STATE,) or np.any(~(eps > 0)):
        raise ValueError(f"eps must be {N_STATE} positive steps, got {eps}")
    dt = float(sim.config.control_period) if hasattr(sim, "config") else 0.05
    A = np.zeros((speeds.size, N_STATE, N_STATE))
    B = np.zeros((speeds.size, N_STATE))
    residual = np.zeros(speeds.size)
    zero = np.zeros(N_STATE)
    for n, v in enumerate(speeds):
        t0 = time.perf_counter()
        f0 = flow_map(sim, v, zero, 0.0)
        residual[n] = float(np.max(np.abs(f0)))
        for j in range(N_STATE):
            dx = np.zeros(N_STATE)
            dx[j] = eps[j]
            A[n, :, j] = (flow_map(sim, v, dx, 0.0) - flow_map(sim, v, -dx, 0.0)) / (2 * eps[j])
        B[n] = (flow_map(sim, v, zero, eps_u) - flow_map(sim, v, zero, -eps_u)) / (2 * eps_u)
        if verbose:
            print(f"  v={v:5.2f} m/s: {time.perf_counter() - t0:5.2f} s, |F(0,0)|={residual[n]:.2e}",
                  file=sys.stderr)
    meta = {"source": "central finite differences of whipple_rl.bicycle.BicycleSimulation, one control step",
            "eps": str(eps.tolist()), "eps_u": eps_u,
            "max_abs_F_at_reference": float(residual.max())}
    config = getattr(sim, "config", None)
    if config is not None:  # every simulation setting, so that a changed default is visible
        from dataclasses import asdict, is_dataclass

        items = asdict(config) if is_dataclass(config) else {}
        for key, value in items.items():
            if isinstance(value, dict):
                for k2, v2 in value.items():
                    meta[f"{key}_{k2}"] = v2
            else:
                meta[key] = value
    try:
        import exudyn

        meta["exudyn"] = exudyn.__version__
    except Exception:  # pragma: no cover
        pass
    return LinearModels(speeds, A, B, dt, meta)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=list(DEFAULT_SPEEDS), help="m/s")
    parser.add_argument("--out", default=str(DEFAULT_MODELS_PATH), help="npz file to write")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    models = linearize_simulation(args.speeds, verbose=True)
    path = models.save(args.out)
    print(f"wrote {path} ({models.speeds.size} speeds, {time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
