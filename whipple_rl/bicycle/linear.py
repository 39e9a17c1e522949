"""Linear stability of the uncontrolled Exudyn bicycle model (not from the published matrices).

The lateral eigenvalues come from a central finite-difference Jacobian of the flow map of
x = [roll, steer, roll_rate, steer_rate] over one period ``horizon`` of the Exudyn simulation
(steering drive off, no steering torque) about upright straight running at ``speed``; each
eigenvalue mu of that Jacobian gives lambda = log(mu) / horizon.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .kinematics import minimal_state
from .parameters import BicycleParameters, SimulationConfig, SteeringDrive
from .simulation import BicycleSimulation

LATERAL_INDICES = (3, 4, 7, 8)  # roll, steer, roll_rate, steer_rate in q


@lru_cache(maxsize=8)
def _simulation(params: BicycleParameters, step_size: float, steps: int, gravity: float,
                spectral_radius: float) -> BicycleSimulation:
    cfg = SimulationConfig(step_size=step_size, steps_per_control=steps,
                           drive=SteeringDrive(P=0.0, D=0.0, enabled=False), gravity=gravity,
                           spectral_radius=spectral_radius, modified_newton=False,
                           newton_relative_tolerance=1e-12, newton_absolute_tolerance=1e-13,
                           adaptive_step=False)
    return BicycleSimulation(params, cfg)


def flow_map_jacobian(speed: float, params: BicycleParameters | None = None, step_size: float = 0.001,
                      horizon: float = 0.05, eps: float = 1e-6, gravity: float = 9.81,
                      spectral_radius: float = 0.9) -> np.ndarray:
    """4x4 Jacobian d x(horizon) / d x(0) of the lateral state about upright straight running."""
    params = BicycleParameters() if params is None else params
    steps = int(round(horizon / step_size))
    if steps < 1 or abs(steps * step_size - horizon) > 1e-12:
        raise ValueError(f"horizon ({horizon}) must be a multiple of step_size ({step_size})")
    sim = _simulation(params, float(step_size), steps, float(gravity), float(spectral_radius))
    base = minimal_state(speed=speed, params=params)
    J = np.zeros((4, 4))
    for k, idx in enumerate(LATERAL_INDICES):
        outs = []
        for sign in (1.0, -1.0):
            q = base.copy()
            q[idx] += sign * eps
            sim.reset(q)
            res = sim.step(0.0)
            if not res.ok:
                raise RuntimeError(f"flow map step failed at speed {speed}: {res.message}")
            outs.append(res.q[list(LATERAL_INDICES)])
        J[:, k] = (outs[0] - outs[1]) / (2.0 * eps)
    return J


def linearized_eigenvalues(speed: float, params: BicycleParameters | None = None, step_size: float = 0.001,
                           horizon: float = 0.05, eps: float = 1e-6, gravity: float = 9.81,
                           spectral_radius: float = 0.9) -> np.ndarray:
    """The 4 lateral eigenvalues (complex, 1/s) of the uncontrolled model at ``speed`` (m/s).

    Sorted by decreasing real part, then decreasing imaginary part.
    """
    if not np.isfinite(speed):
        raise ValueError(f"speed must be finite, got {speed!r}")
    J = flow_map_jacobian(speed, params, step_size, horizon, eps, gravity, spectral_radius)
    mu = np.linalg.eigvals(J).astype(complex)
    lam = np.log(mu) / horizon
    order = np.lexsort((-lam.imag, -lam.real))
    return lam[order]


def _weave_growth(speed, **kw) -> float:
    lam = linearized_eigenvalues(speed, **kw)
    osc = lam[np.abs(lam.imag) > 1e-6]
    return float(osc.real.max()) if len(osc) else float("nan")


def _capsize_growth(speed, **kw) -> float:
    lam = linearized_eigenvalues(speed, **kw)
    real = lam[np.abs(lam.imag) <= 1e-6]
    return float(real.real.max())


def _bisect(f, a, b, tol):
    fa, fb = f(a), f(b)
    if not (np.sign(fa) != np.sign(fb)):
        raise ValueError(f"no sign change between {a} and {b} m/s ({fa}, {fb})")
    while b - a > tol:
        m = 0.5 * (a + b)
        fm = f(m)
        if np.sign(fm) == np.sign(fa):
            a, fa = m, fm
        else:
            b, fb = m, fm
    # linear interpolation inside the final bracket
    return a - fa * (b - a) / (fb - fa)


def weave_speed(lo: float = 3.5, hi: float = 5.0, tol: float = 1e-3, **kw) -> float:
    """Speed (m/s) where the weave mode (oscillatory pair) becomes stable."""
    return _bisect(lambda v: _weave_growth(v, **kw), lo, hi, tol)


def capsize_speed(lo: float = 5.5, hi: float = 7.0, tol: float = 1e-3, **kw) -> float:
    """Speed (m/s) where the capsize mode (real) becomes unstable."""
    return _bisect(lambda v: _capsize_growth(v, **kw), lo, hi, tol)
