"""Rides, speed sweeps, metrics and figures of the paper's evaluation (section 5.3-5.4).

``ride`` and ``sweep`` need the env (torch, Exudyn); ``metrics`` and ``figures`` only numpy and
matplotlib. See docs/evaluation.md.
"""
from whipple_rl.evaluation.metrics import (DEFAULT_SPEEDS, aggregate_T, distance_metrics, parse_speeds,
                                           policy_summary)


def ride(*args, **kwargs):
    """One ride: see :func:`whipple_rl.evaluation.rides.ride`."""
    from whipple_rl.evaluation.rides import ride as _ride

    return _ride(*args, **kwargs)


def sweep(*args, **kwargs):
    """A speed sweep: see :func:`whipple_rl.evaluation.sweeps.sweep`."""
    from whipple_rl.evaluation.sweeps import sweep as _sweep

    return _sweep(*args, **kwargs)


__all__ = ["DEFAULT_SPEEDS", "aggregate_T", "distance_metrics", "parse_speeds", "policy_summary", "ride", "sweep"]
