"""Exudyn solution files of a ride, for Exudyn's own 3D viewer.

:func:`write_solution_file` writes the ODE2 coordinates recorded by ``ride(..., record_ode2=True)``
(one row per control step, 0.05 s) in Exudyn's text solution format (readable by
``exudyn.utilities.LoadSolutionFile``). :func:`view_solution` rebuilds the bicycle model and opens
``exudyn.interactive.SolutionViewer`` on it (needs a display).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def write_solution_file(result, out: str | Path) -> Path:
    """Write ``result.ode2`` (n, n_ode2) with the ride times as an Exudyn coordinates solution file."""
    if getattr(result, "ode2", None) is None:
        raise ValueError("the ride has no recorded Exudyn coordinates: ride(..., record_ode2=True)")
    ode2 = np.asarray(result.ode2, dtype=float)
    t = np.asarray(result.t, dtype=float)[: len(ode2)]
    n = ode2.shape[1]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w") as fh:
        fh.write("#Exudyn generalized alpha solver solution file (written by whipple-rl ride)\n")
        fh.write(f"#policy = {result.policy}; path = {result.path_name}; speed = {result.speed:g} m/s\n")
        fh.write("#one row per control step (0.05 s): time, ODE2 coordinates (displacements w.r.t. the reference)\n")
        fh.write(f"#number of system coordinates [nODE2, nODE1, nAlgebraic, nData] = [{n},0,0,0]\n")
        fh.write(f"#number of written coordinates [nODE2, nVel2, nAcc2, nODE1, nVel1, nAlgebraic, nData] = [{n},0,0,0,0,0,0]\n")
        fh.write(f"#total columns exported  (excl. time) = {n}\n")
        fh.write(f"#number of time steps (planned) = {len(t)}\n")
        fh.write("#\n")
        for ti, row in zip(t, ode2):
            fh.write(",".join([repr(float(ti))] + [f"{v:.12g}" for v in row]) + "\n")
    return out


def view_solution(path: str | Path) -> None:  # pragma: no cover - needs a display
    """Open Exudyn's SolutionViewer on a solution file written by :func:`write_solution_file`."""
    import exudyn.interactive
    import exudyn.utilities

    from whipple_rl.bicycle import BicycleSimulation

    sim = BicycleSimulation()
    solution = exudyn.utilities.LoadSolutionFile(str(path), verbose=False)
    exudyn.interactive.SolutionViewer(sim.mbs, solution)  # starts and stops the renderer itself


if __name__ == "__main__":  # pragma: no cover
    import sys

    if len(sys.argv) != 2:
        sys.exit("usage: python -m whipple_rl.evaluation.exudyn_solution exudyn_solution.txt")
    view_solution(sys.argv[1])
