"""Measure the LQR baseline like the paper measures an agent (slow: minutes per speed; not a test).

Rides with ``whipple_rl.evaluation.sweep``: the benchmark path once around and random paths of
curriculum part 4 (30 s rides), at the given speeds; prints a markdown table of the mean and max
distance d(P, P_P0) per speed and path kind, writes the rows as JSON and the figures
``baseline_T_*.png`` and ``baseline_distances_*.png`` (docs/baseline.md shows them).

    python -m whipple_rl.evaluation.lqr_report --out-json baseline_rides.json --figures docs/img --n-random 3
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

#: the paper's speeds: 2..7 m/s in 0.25 m/s steps
PAPER_SPEEDS = tuple(np.round(np.arange(2.0, 7.0 + 1e-9, 0.25), 2))


def measure(policy="lqr", benchmark_speeds=PAPER_SPEEDS, random_speeds=PAPER_SPEEDS, n_random: int = 3,
            seed: int = 0, workers: int = 1, label: str = "lqr", settings: str | None = None,
            progress=None) -> list[dict]:
    """Result rows of ``whipple_rl.evaluation.sweep`` for the benchmark path and random paths."""
    from whipple_rl.evaluation import sweep

    rows = []
    if benchmark_speeds:
        rows += sweep([policy], speeds=list(benchmark_speeds), paths=["benchmark"], labels=[label], seed=seed,
                      settings=settings, workers=workers, progress=progress)
    if random_speeds:
        rows += sweep([policy], speeds=list(random_speeds), paths=["random"], labels=[label], seed=seed,
                      n_random=n_random, settings=settings, workers=workers, progress=progress)
    return rows


def table(rows: list[dict]) -> str:
    """Markdown table: per path kind and speed, mean of the mean distances (T), max distance, failures."""
    groups: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["path"], float(r["speed"]))].append(r)
    lines = ["| path | v (m/s) | rides | T(v) = mean distance (m) | max distance (m) | failed |",
             "|---|---|---|---|---|---|"]
    for (kind, v), rs in sorted(groups.items()):
        mean = np.mean([r["mean_distance"] for r in rs])
        mx = np.max([r["max_distance"] for r in rs])
        failed = [r.get("failure_reason") or "failed" for r in rs if r["failed"]]
        lines.append(f"| {kind} | {v:.2f} | {len(rs)} | {mean:.3f} | {mx:.3f} | "
                     f"{len(failed)}{' (' + ', '.join(failed) + ')' if failed else ''} |")
    return "\n".join(lines)


def figures(rows: list[dict], out_dir: "str | Path", prefix: str = "baseline_") -> list[Path]:
    """T(v) and mean/max distance figures per path kind, written to ``out_dir``; returns the paths."""
    from whipple_rl.evaluation.figures import plot_distances_over_speed, plot_T_over_speed

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for kind in sorted({r["path"] for r in rows}):
        written.append(plot_T_over_speed(rows, out_dir / f"{prefix}T_{kind}.png", path_kind=kind,
                                         title=f"LQR baseline: T(v) on {kind} paths"))
        written.append(plot_distances_over_speed(rows, out_dir / f"{prefix}distances_{kind}.png",
                                                 path_kind=kind,
                                                 title=f"LQR baseline: mean and max distance, {kind} paths"))
    return written


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--benchmark-speeds", type=float, nargs="*", default=list(PAPER_SPEEDS))
    p.add_argument("--random-speeds", type=float, nargs="*", default=list(PAPER_SPEEDS))
    p.add_argument("--n-random", type=int, default=3, help="random paths per speed")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--settings", default=None)
    p.add_argument("--out-json", default=None)
    p.add_argument("--figures", default=None, help="folder for the figures")
    args = p.parse_args(argv)
    t0 = time.perf_counter()

    def progress(row):
        print(f"  {row['path']:9s} v={row['speed']:5.2f} mean={row['mean_distance']:.3f} "
              f"max={row['max_distance']:.3f} failed={row['failed']} {row.get('failure_reason', '')} "
              f"({row['wall_time_s']:.1f} s)", file=sys.stderr, flush=True)

    rows = measure(benchmark_speeds=args.benchmark_speeds, random_speeds=args.random_speeds,
                   n_random=args.n_random, seed=args.seed, workers=args.workers, settings=args.settings,
                   progress=progress)
    clean = [{k: v for k, v in r.items() if k != "result"} for r in rows]
    if args.out_json:
        Path(args.out_json).write_text(json.dumps(clean, indent=1, default=float))
    print(table(clean))
    if args.figures:
        for f in figures(clean, args.figures):
            print(f"wrote {f}", file=sys.stderr)
    print(f"{len(rows)} rides in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
