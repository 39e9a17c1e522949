"""``whipple-rl demo``: the shipped agent around the benchmark path at 2, 4.5 and 7 m/s.

Prints a table (speed, mean and max distance, failed), writes the evaluation figures to
``./whipple-rl-demo/``. Without a shipped agent it says so and rides the classical LQR baseline.
"""
from __future__ import annotations

import time

from whipple_rl.evaluation._cli import eprint, write_json

DEMO_SPEEDS = "2,4.5,7"


def add_arguments(parser) -> None:
    parser.add_argument("--policy", default="pretrained",
                        help="policy to ride (default: pretrained, the shipped agent; falls back to lqr)")
    parser.add_argument("--speeds", default=DEMO_SPEEDS, help=f"speeds in m/s (default: {DEMO_SPEEDS})")
    parser.add_argument("--out", default="whipple-rl-demo", help="output folder (default: ./whipple-rl-demo)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: 2)")
    parser.add_argument("--duration", type=float, default=None,
                        help="ride only the first DURATION s of the path (default: once around)")


def choose_policy(spec: str):
    """(policy spec or object, label, notices): ``spec`` if it loads, else lqr, else a hand-written policy."""
    from whipple_rl.evaluation.policies import PretrainedNotAvailableError, load_policy

    notices = []
    try:
        load_policy(spec)
        return spec, spec, notices
    except PretrainedNotAvailableError:
        notices.append("NOTICE: no trained agent is shipped yet (whipple_rl/assets/pretrained.pt is missing); "
                       "riding the classical LQR baseline instead (--policy lqr).")
    except Exception as exc:  # noqa: BLE001 - the demo must not crash on a bad policy
        notices.append(f"NOTICE: policy {spec!r} cannot be loaded ({type(exc).__name__}: {exc}); "
                       "riding the classical LQR baseline instead.")
    try:
        load_policy("lqr")
        return "lqr", "lqr", notices
    except Exception as exc:  # noqa: BLE001
        from whipple_rl.evaluation.simple_policy import SteerIntoLeanPolicy

        notices.append(f"NOTICE: the LQR baseline is not available ({type(exc).__name__}: {exc}); riding a "
                       "hand-written steer-into-the-lean policy instead (it may fall at low speed).")
        return SteerIntoLeanPolicy(), "steer-into-lean", notices


def demo(policy="pretrained", speeds=DEMO_SPEEDS, out="whipple-rl-demo", workers=None, progress=True,
         duration=None) -> dict:
    """Ride, print the table, write figures and ``demo.json``; returns the record."""
    from pathlib import Path

    from whipple_rl.evaluation.figures import (plot_distance_by_segment, plot_distances_over_speed,
                                               plot_ride_over_arclength, plot_trajectory)
    from whipple_rl.evaluation.metrics import parse_speeds
    from whipple_rl.evaluation.sweeps import rows_without_results, sweep

    speeds = parse_speeds(speeds)
    spec, label, notices = choose_policy(policy)
    for n in notices:
        print(n)
    start = time.perf_counter()
    if duration is not None and not duration > 0:
        raise ValueError(f"duration must be > 0 s, got {duration!r}")
    rows = sweep([spec], speeds, ["benchmark"], labels=[label], workers=workers, progress=progress,
                 keep_results=True, benchmark_duration=duration)
    wall = time.perf_counter() - start
    how = "once around" if duration is None else f"the first {duration:g} s"
    print(f"\n{label} on the benchmark path ({rows[0]['result'].path.length:.0f} m, {how}):")
    print(f"{'speed (m/s)':>11}  {'mean dist (m)':>13}  {'max dist (m)':>12}  {'failed':>6}")
    for r in rows:
        failed = f"yes: {r['failure_reason']}" if r["failed"] else "no"
        print(f"{r['speed']:11.2f}  {r['mean_distance']:13.3f}  {r['max_distance']:12.3f}  {failed:>6}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clean = rows_without_results(rows)
    figures = [plot_distances_over_speed(clean, out / "distances_over_speed.png", policy=label)]
    for r in rows:
        res = r["result"]
        tag = f"{res.speed:g}".replace(".", "_")
        figures.append(plot_ride_over_arclength(res, out / f"ride_over_arclength_{tag}.png"))
        figures.append(plot_trajectory(res, out / f"trajectory_{tag}.png"))
        figures.append(plot_distance_by_segment(res, out / f"distance_by_segment_{tag}.png"))
    record = {"policy": label, "notices": notices, "results": clean, "wall_time_s": round(wall, 2),
              "figures": [str(f) for f in figures]}
    write_json(record, out / "demo.json")
    print(f"\nfigures in {out}/ ({len(figures)} PNG); rides took {wall:.1f} s")
    return record


def run(args) -> int:
    try:
        demo(args.policy, args.speeds, args.out, workers=args.workers, duration=args.duration)
    except ValueError as exc:
        eprint(f"error: {exc}")
        return 2
    except Exception as exc:  # noqa: BLE001 - report, do not dump a traceback on the user
        eprint(f"error: the demo failed: {type(exc).__name__}: {exc}")
        return 1
    return 0
