"""``whipple-rl sweep``: train a grid of settings x seeds, locally (processes) or on a Ray cluster,
then tabulate the learning steps to the end of the curriculum per setting (mean, std; paper fig. 8)
and plot them.

Each run is ``whipple-rl train`` in its own process writing ``OUT/<settings>/seed<k>``, with the
``paper`` recipe unless ``--recipe`` says otherwise (the grid reproduces the paper's figure 8); a
finished grid can be re-tabulated with ``--report-only``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path


def parse_seeds(text: str) -> list[int]:
    """"0-4" -> [0, 1, 2, 3, 4]; "0,2,5" -> [0, 2, 5]; mixtures allowed."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            a, b = part.split("-", 1) if not part.startswith("-") else (part, "")
            lo, hi = int(a), int(b)
            if hi < lo:
                raise ValueError(f"--seeds range {part!r} is empty")
            seeds.extend(range(lo, hi + 1))
        else:
            seeds.append(int(part))
    if not seeds:
        raise ValueError(f"--seeds {text!r} names no seed")
    return seeds


@dataclass(frozen=True)
class RunSpec:
    settings: str
    seed: int
    out: str
    total_steps: int
    preset: str
    extra: tuple = ()
    recipe: str = "paper"   # trainers.recipes: what each run trains besides its settings

    def command(self) -> list[str]:
        return [sys.executable, "-m", "whipple_rl.cli", "train", "--recipe", self.recipe, "--settings",
                self.settings, "--seed", str(self.seed), "--total-steps", str(self.total_steps), "--out", self.out,
                "--preset", self.preset, "--no-progress", *self.extra]


def run_one(spec: RunSpec) -> dict:
    """Run one training process (resuming if its folder holds a checkpoint); returns its outcome."""
    out = Path(spec.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = spec.command()
    if (out / "checkpoint.pt").exists():
        cmd.append("--resume")
    with open(out / "train.log", "a") as log:
        rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))
    return {"settings": spec.settings, "seed": spec.seed, "returncode": rc, "out": spec.out}


def run_local(specs: list[RunSpec], jobs: int) -> list[dict]:
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        return list(pool.map(run_one, specs))


def run_ray(specs: list[RunSpec], address: str | None, cpus_per_run: float = 2.0) -> list[dict]:
    """Run the specs as Ray tasks (``address`` None: start a local Ray); each task runs one
    ``whipple-rl train`` process on whichever node Ray places it (the run folders must be on a
    file system all nodes share)."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--backend ray needs Ray: pip install 'whipple-rl[distributed]'") from exc
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False, include_dashboard=False)
    try:
        remote = ray.remote(num_cpus=cpus_per_run)(run_one)
        return ray.get([remote.remote(s) for s in specs])
    finally:
        ray.shutdown()


def tabulate(out: str | os.PathLike, settings: list[str], seeds: list[int]) -> list[dict]:
    """Per setting: runs found, runs that completed the curriculum, mean/std steps to its end."""
    import numpy as np

    rows = []
    for s in settings:
        done, found, parts = [], 0, []
        for k in seeds:
            f = Path(out) / s / f"seed{k}" / "summary.json"
            if not f.exists():
                continue
            found += 1
            d = json.loads(f.read_text())
            parts.append(int(d.get("curriculum_part", 1)))
            if d.get("curriculum_complete") and d.get("steps_to_curriculum_end") is not None:
                done.append(int(d["steps_to_curriculum_end"]))
        rows.append({"settings": s, "runs": found, "completed": len(done),
                     "mean_steps": float(np.mean(done)) if done else None,
                     "std_steps": float(np.std(done)) if done else None,
                     "max_part": max(parts) if parts else None})
    return rows


def write_report(out: str | os.PathLike, rows: list[dict]) -> None:
    """OUT/sweep.csv, OUT/sweep.md and OUT/sweep.png (bar chart with std error bars)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cols = ["settings", "runs", "completed", "mean_steps", "std_steps", "max_part"]
    (out / "sweep.csv").write_text(",".join(cols) + "\n" + "".join(
        ",".join("" if r[c] is None else str(r[c]) for c in cols) + "\n" for r in rows))
    md = ["| settings | runs | completed | steps to curriculum end (mean) | std | max part |",
          "|---|---|---|---|---|---|"]
    for r in rows:
        fmt = (lambda v: "-" if v is None else f"{v:.0f}")
        md.append(f"| {r['settings']} | {r['runs']} | {r['completed']} | {fmt(r['mean_steps'])} | "
                  f"{fmt(r['std_steps'])} | {r['max_part'] if r['max_part'] is not None else '-'} |")
    (out / "sweep.md").write_text("\n".join(md) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = range(len(rows))
    means = [r["mean_steps"] or 0.0 for r in rows]
    stds = [r["std_steps"] or 0.0 for r in rows]
    ax.bar(x, means, yerr=stds, capsize=4, color=["C0" if r["completed"] == r["runs"] and r["runs"] else "C1"
                                                  for r in rows])
    ax.set_xticks(list(x), [r["settings"] + ("" if r["completed"] == r["runs"] else "*") for r in rows])
    ax.set_ylabel("learning steps to curriculum end")
    ax.set_title("* not all runs completed the curriculum", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "sweep.png", dpi=120)
    plt.close(fig)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--settings", default="prop,alt1,alt2,alt3,alt4,alt5", help="comma-separated settings")
    parser.add_argument("--seeds", default="0-4", help="seeds, e.g. 0-4 or 0,2,3")
    parser.add_argument("--out", required=True, help="sweep folder (one sub-folder per run)")
    parser.add_argument("--total-steps", type=int, default=2_000_000, help="learning steps per run")
    parser.add_argument("--preset", default="fast", help="hyper-parameter preset of every run")
    parser.add_argument("--recipe", default="paper", choices=("paper", "residual"),
                        help="what every run trains besides its settings (trainers.recipes; default paper, "
                             "the paper's method, as its figure 8)")
    parser.add_argument("--backend", choices=["local", "ray"], default="local")
    parser.add_argument("--address", default=None, help="Ray cluster address (default: start a local Ray)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="local runs at a time (each run uses 2 worker processes)")
    parser.add_argument("--cpus-per-run", type=float, default=2.0, help="Ray CPUs reserved per run")
    parser.add_argument("--report-only", action="store_true", help="only tabulate existing runs")
    # test seam: pass --standin-env --workers 1 to every run
    parser.add_argument("--standin-env", action="store_true", help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    from whipple_rl.settings import get_settings

    try:
        settings = [s.strip() for s in args.settings.split(",") if s.strip()]
        for s in settings:
            get_settings(s)
        seeds = parse_seeds(args.seeds)
    except ValueError as exc:
        print(f"whipple-rl sweep: error: {exc}", file=sys.stderr)
        return 2
    extra = ("--standin-env", "--workers", "1") if args.standin_env else ()
    specs = [RunSpec(s, k, str(Path(args.out) / s / f"seed{k}"), args.total_steps, args.preset, extra, args.recipe)
             for s in settings for k in seeds]
    failed = []
    if not args.report_only:
        try:
            results = (run_ray(specs, args.address, args.cpus_per_run) if args.backend == "ray"
                       else run_local(specs, args.jobs))
        except RuntimeError as exc:
            print(f"whipple-rl sweep: error: {exc}", file=sys.stderr)
            return 2
        failed = [r for r in results if r["returncode"] != 0]
        for r in failed:
            print(f"run {r['settings']} seed {r['seed']} failed (exit {r['returncode']}); see {r['out']}/train.log",
                  file=sys.stderr)
    rows = tabulate(args.out, settings, seeds)
    write_report(args.out, rows)
    print(Path(args.out, "sweep.md").read_text())
    return 1 if failed else 0
