"""``whipple-rl ride``: one ride with its figures (and optionally a GIF and an Exudyn solution file), and
its mean and max distance per segment of the path (``RideResult.segment_metrics``).

    whipple-rl ride --policy P --path benchmark|random|FILE --speed 4 --out DIR [--animate] [--exudyn-solution]

FILE: your own path, a .json file of elements or a .csv of waypoints (``whipple_rl.paths.files``).
"""
from __future__ import annotations

import json
import sys

from whipple_rl.evaluation._cli import add_policy_argument, eprint, fail, to_jsonable, write_json


def add_arguments(parser) -> None:
    add_policy_argument(parser)
    parser.add_argument("--path", default="benchmark",
                        help="benchmark (once around), random (a random path of curriculum part 4 from the "
                             "origin, --seed) or FILE: a .json file of elements or a .csv of waypoints x, y in m, "
                             "ridden to its end (once around if closed) (default: benchmark)")
    parser.add_argument("--speed", default="4", help="forward speed in m/s, in (0, 10] (default: 4)")
    parser.add_argument("--duration", type=float, default=None,
                        help="ride time in s (default: once around the benchmark path; 30 s on a random path)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random path (default: 0)")
    parser.add_argument("--out", default="whipple-rl-ride", help="output folder (default: ./whipple-rl-ride)")
    parser.add_argument("--animate", action="store_true", help="also write ride.gif (top view with preview points)")
    parser.add_argument("--exudyn-solution", action="store_true",
                        help="also write exudyn_solution.txt for Exudyn's 3D SolutionViewer "
                             "(view it with: python -m whipple_rl.evaluation.exudyn_solution FILE)")
    parser.add_argument("--json", action="store_true", help="print the ride summary as JSON")


def ride_and_plot(policy, path_kind, speed, out, duration=None, seed=0, animate=False, exudyn_solution=False,
                  settings=None, label=None) -> dict:
    """One ride with figures in ``out``; returns the summary written to ``out/ride.json``."""
    from pathlib import Path

    import numpy as np

    from whipple_rl.evaluation.figures import plot_distance_by_segment, plot_ride_over_arclength, plot_trajectory
    from whipple_rl.evaluation.metrics import check_speed
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.evaluation.sweeps import RANDOM_DURATION, random_eval_path
    from whipple_rl.paths import benchmark_path

    speed = check_speed(speed)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if path_kind == "benchmark":
        path, path_name = benchmark_path(), "benchmark"
    elif path_kind == "random":
        duration = RANDOM_DURATION if duration is None else duration
        path, path_name = random_eval_path(seed, 0, 0, duration=duration, max_speed=max(7.0, speed)), "random"
    elif isinstance(path_kind, (str, Path)) and (Path(path_kind).suffix.lower() in (".json", ".csv")
                                                 or Path(path_kind).is_file()):
        from whipple_rl.paths.files import load_path_file

        path, path_name = load_path_file(path_kind), Path(path_kind).name
    else:
        raise ValueError(f"path must be 'benchmark', 'random' or a path file (.json elements, .csv waypoints), "
                         f"got {path_kind!r}")
    result = ride(policy, path, speed, duration=duration, settings=settings, label=label or str(policy),
                  path_name=path_name, record_ode2=exudyn_solution)
    figures = [plot_ride_over_arclength(result, out / "ride_over_arclength.png"),
               plot_trajectory(result, out / "trajectory.png"),
               plot_distance_by_segment(result, out / "distance_by_segment.png")]
    if animate:
        from whipple_rl.evaluation.animation import animate_ride

        figures.append(animate_ride(result, out / "ride.gif"))
    if exudyn_solution:
        from whipple_rl.evaluation.exudyn_solution import write_solution_file

        figures.append(write_solution_file(result, out / "exudyn_solution.txt"))
    np.savez_compressed(out / "ride.npz", t=result.t, q=result.q, t0=result.t0, s=result.s, preview=result.preview,
                        action=result.action, P=result.P, Q=result.Q, observation=result.observation)
    summary = dict(result.summary(), policy=result.policy, settings=result.settings, path=path_name,
                   path_length_m=float(path.length), path_seed=seed if path_kind == "random" else None,
                   clipped_actions=result.clipped_actions,
                   segments=[m.as_dict() for m in result.segment_metrics()], files=[str(f) for f in figures] + [str(out / "ride.npz")])
    write_json(summary, out / "ride.json")
    return summary


def format_segments(rows) -> str:
    """The per-segment table of ``ride.json``'s ``segments`` rows (distances in m, shares in %)."""
    lines = [f"{'segment':<18} {'time %':>7} {'mean m':>7} {'max m':>7} {'share of sum %':>15}"]
    for r in rows:
        if r["samples"] == 0:
            lines.append(f"{r['segment']:<18} {0.0:7.1f} {'-':>7} {'-':>7} {0.0:15.1f}")
            continue
        lines.append(f"{r['segment']:<18} {100 * r['time_share']:7.1f} {r['mean_distance']:7.3f} "
                     f"{r['max_distance']:7.3f} {100 * r['distance_share']:15.1f}")
    return "\n".join(lines)


def run(args) -> int:
    try:
        summary = ride_and_plot(args.policy, args.path, args.speed, args.out, duration=args.duration, seed=args.seed,
                                animate=args.animate, exudyn_solution=args.exudyn_solution, settings=args.settings)
    except (ValueError, FileNotFoundError, NotImplementedError, ImportError) as exc:
        return fail(str(exc))
    if args.json:
        json.dump(to_jsonable(summary), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        state = f"FAILED ({summary['failure_reason']})" if summary["failed"] else "ok"
        print(f"{summary['policy']} on the {summary['path']} path at {summary['speed']:g} m/s: {state}; "
              f"mean distance {summary['mean_distance']:.3f} m, max distance {summary['max_distance']:.3f} m, "
              f"{summary['ride_time_s']:.1f} s ridden in {summary['wall_time_s']:.1f} s")
        print(format_segments(summary["segments"]))
    eprint(f"wrote {args.out}/ride.json and figures")
    return 0
