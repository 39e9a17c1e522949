"""``whipple-rl evaluate``: speed sweeps of one or more policies, metrics.json and the T(v) figures.

    whipple-rl evaluate --policy P[,P2,...] --paths benchmark,random --speeds 2:7:0.25 --out DIR [--json]
    whipple-rl evaluate --policy P[,P2,...] --path FILE --speeds 2:7:0.25 --out DIR   (your own path)
"""
from __future__ import annotations

import json
import sys
import time

from whipple_rl.evaluation._cli import (add_policy_argument, eprint, fail, safe_name, to_jsonable, unique_labels,
                                        write_json)


def add_arguments(parser) -> None:
    add_policy_argument(parser, multiple=True)
    parser.add_argument("--paths", default="benchmark,random",
                        help="path kinds, comma list of benchmark, random (default: benchmark,random)")
    parser.add_argument("--speeds", default="2:7:0.25",
                        help="speeds in m/s: start:stop:step (inclusive) or v1,v2,... in (0, 10] "
                             "(default: 2:7:0.25, the paper's 21 speeds)")
    parser.add_argument("--path", default=None, metavar="FILE",
                        help="ride your own path (instead of --paths) at every speed, to its end (once around if "
                             "closed): a .json file of elements or a .csv of waypoints x, y in m")
    parser.add_argument("--out", default="whipple-rl-eval", help="output folder (default: ./whipple-rl-eval)")
    parser.add_argument("--json", action="store_true", help="also print metrics.json to stdout")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random paths (default: 0)")
    parser.add_argument("--n-random", type=int, default=1, help="random paths per speed (default: 1)")
    parser.add_argument("--random-duration", type=float, default=30.0,
                        help="duration of a ride on a random path in s (default: 30)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: 2 or the core count)")
    parser.add_argument("--no-figures", action="store_true", help="write metrics.json only")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def evaluate(policies, speeds, paths, out, seed=0, n_random=1, random_duration=30.0, workers=None,
             settings=None, figures=True, progress=True, labels=None, path_file=None) -> dict:
    """Run the sweep and write ``out/metrics.json`` (and figures); returns the metrics object.

    path_file: ride this path file (``whipple_rl.paths.files.load_path_file``) instead of ``paths``.
    """
    from pathlib import Path

    import whipple_rl
    from whipple_rl.evaluation.metrics import aggregate_T, parse_speeds, policy_summary
    from whipple_rl.evaluation.sweeps import parse_path_kinds, rows_without_results, sweep
    from whipple_rl.evaluation.policies import load_policy

    speeds = parse_speeds(speeds)
    custom_path = None
    if path_file is not None:   # read (and checked) before any ride
        from whipple_rl.paths.files import load_path_file

        custom_path = load_path_file(path_file)
        paths = [safe_name(Path(path_file).stem)]
    else:
        paths = parse_path_kinds(paths)
    labels = labels or unique_labels(list(policies))
    # load once here: bad names, foreign files and layout mismatches fail before any ride
    described = []
    for spec, label in zip(policies, labels):
        policy = load_policy(spec, settings=settings)
        described.append({"label": label, "spec": str(spec), "settings": policy.settings,
                          "feature_names": list(policy.feature_names)})
    start = time.perf_counter()
    if custom_path is None:
        rows = sweep(list(policies), speeds, paths, labels=labels, seed=seed, n_random=n_random, settings=settings,
                     workers=workers, progress=progress, random_duration=random_duration)
    else:
        rows = _custom_path_rows(policies, labels, custom_path, paths[0], speeds, settings, workers, progress)
    wall = time.perf_counter() - start
    rows = rows_without_results(rows)
    from whipple_rl.evaluation.policies import baseline_name

    by_settings: dict[str, list[str]] = {}
    agents: list[str] = []
    for d in described:   # agents trained with the same settings form one T(v) curve; a baseline its own
        name = baseline_name(d["spec"])
        key = f"{name} (baseline)" if name else d["settings"]
        by_settings.setdefault(key, []).append(d["label"])
        if not name:
            agents.append(d["label"])
    agents = agents or list(labels)   # T(v) is over the agents; only baselines given: over those
    metrics = {
        "results": rows,
        "T": [a.as_dict() for a in aggregate_T(rows, policies=agents)],
        "T_policies": agents,
        "T_by_settings": [dict(a.as_dict(), settings=name) for name, members in by_settings.items()
                          for a in aggregate_T(rows, policies=members)],
        "summary": policy_summary(rows),
        "policies": described,
        "speeds": speeds, "paths": paths, "path_file": None if path_file is None else str(path_file), "seed": seed, "n_random": n_random, "random_duration_s": random_duration,
        "settings": settings, "library_version": whipple_rl.__version__, "wall_time_s": round(wall, 3),
        "units": {"speed": "m/s", "distance": "m"}, "figures": [],
    }
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if figures:
        written = write_sweep_figures(rows, out, labels, paths, by_settings, agents)
        written += write_training_figures(policies, labels, out)
        metrics["figures"] = [str(p) for p in written]
    write_json(metrics, out / "metrics.json")
    return metrics


def _custom_path_rows(policies, labels, path, name, speeds, settings, workers, progress) -> list[dict]:
    """Every policy at every speed on ``path`` (the robustness suite's nominal rides), as sweep rows."""
    from whipple_rl.evaluation.robustness import RidePlan, run_suite

    plan = RidePlan(benchmark_speeds=tuple(speeds), benchmark_duration=None, path=path, path_name=name)
    record = run_suite(list(policies), labels=labels, plan=plan, families=[], settings=settings, workers=workers,
                       progress=progress)
    return [{"path": name, "speed": r["speed"], "policy": r["policy"], "mean_distance": r["mean_distance"],
             "max_distance": r["max_distance"], "failed": r["failed"], "failure_reason": r["message"],
             "steps": r["steps"], "ride_time_s": r["ride_time_s"], "wall_time_s": r["wall_time_s"]}
            for r in record["rides"]]


def write_sweep_figures(rows, out, labels, paths, by_settings=None, agents=None):
    from whipple_rl.evaluation.figures import plot_distances_over_speed, plot_segments_over_speed, plot_T_over_speed

    written = []
    for kind in paths:
        written.append(plot_T_over_speed(rows, out / f"T_over_speed_{kind}.png", path_kind=kind))
        if by_settings and len(by_settings) < len(labels):   # several agents per settings
            groups = {f"{name} ({len(m)} agents)": m for name, m in by_settings.items()}
            written.append(plot_T_over_speed(rows, out / f"T_over_speed_{kind}_by_settings.png", path_kind=kind,
                                             groups=groups, title=f"T(v) per settings on {kind} paths"))
        group = list(agents) if agents else list(labels)   # the agents, without a baseline
        if len(group) > 1:  # T(v) over all agents together
            written.append(plot_T_over_speed(rows, out / f"T_over_speed_{kind}_all_agents.png", path_kind=kind,
                                             groups={f"all {len(group)} agents": group},
                                             title=f"T(v) over {len(group)} agents on {kind} paths"))
        for label in labels:
            written.append(plot_distances_over_speed(rows, out / f"distances_{safe_name(label)}_{kind}.png",
                                                     policy=label, path_kind=kind))
            if kind == "benchmark" and any(r["policy"] == label and r.get("segments") for r in rows):
                written.append(plot_segments_over_speed(rows, out / f"segments_{safe_name(label)}_benchmark.png",
                                                        policy=label))
    return written


def write_training_figures(policies, labels, out):
    """Validation curve and curriculum parts for every policy given as a run folder (paper fig. 8)."""
    from pathlib import Path

    from whipple_rl.evaluation.figures import plot_training

    written = []
    for spec, label in zip(policies, labels):
        run_dir = Path(str(spec))
        if not run_dir.is_dir():
            continue
        try:
            written.append(plot_training(run_dir, out / f"training_{safe_name(label)}.png"))
        except FileNotFoundError as exc:
            eprint(f"note: no training figure for {spec}: {exc}")
    return written


def run(args) -> int:
    from whipple_rl.evaluation.policies import split_policy_list

    try:
        policies = split_policy_list(args.policy)
        metrics = evaluate(policies, args.speeds, args.paths, args.out, seed=args.seed, n_random=args.n_random,
                           random_duration=args.random_duration, workers=args.workers, settings=args.settings,
                           figures=not args.no_figures, progress=not args.no_progress, path_file=args.path)
    except (ValueError, FileNotFoundError, NotImplementedError, ImportError) as exc:
        return fail(str(exc))
    if args.json:
        json.dump(to_jsonable(metrics), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        for s in metrics["summary"]:
            print(f"{s['policy']:<24} {s['path']:<9} rides {s['rides']:3d}  failed {s['failed_rides']:2d}  "
                  f"max mean distance {s['max_mean_distance']:.3f} m (at {s['speed_of_max_mean_distance']:g} m/s)  "
                  f"max distance {s['max_max_distance']:.3f} m (at {s['speed_of_max_max_distance']:g} m/s)")
    eprint(f"wrote {args.out}/metrics.json ({len(metrics['results'])} rides, {metrics['wall_time_s']:.1f} s)")
    return 0
