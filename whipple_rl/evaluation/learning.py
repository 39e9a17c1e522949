"""The learning benchmark's evaluation: does a trained run give an agent at the paper's level, and when?

``benchmarks/learning.py`` trains seeds and calls these functions; they work on finished run folders
(``summary.json``, ``policy.pt``, ``validated/``) and on sweep rows, so that they can be used and
tested without training (docs/learning-benchmark.md).

"Meets the paper": the paper's best agent (``prop`` settings, its table of the selected agents)
rode the benchmark path at every speed 2..7 m/s (0.25 m/s steps) without failure, with a mean
distance d(P, P_P0) of at most 0.09 m and a max distance of at most 0.69 m (both reached at 7 m/s),
and no agent of the paper failed on the random paths of the training family. An agent meets the
paper when, at every speed of the plan, its benchmark ride does not fail and stays within
``PAPER_MEAN_DISTANCE`` and ``PAPER_MAX_DISTANCE``, and none of its random-path rides fails (the
paper gives no distance bound on the random paths).

Times: ``summary.json`` gives the run time (``wall_seconds``) but its validations carry only their
learning step. Where a validation has no ``wall_seconds`` of its own, the minutes at a step are
estimated as ``step * wall_seconds / steps`` (the run's mean rate) and marked ``"approximate"``.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from whipple_rl.evaluation.metrics import DEFAULT_SPEEDS

#: the paper's best agent on the benchmark path: largest mean distance over the speeds (m)
PAPER_MEAN_DISTANCE = 0.09
#: the paper's best agent on the benchmark path: largest max distance over the speeds (m)
PAPER_MAX_DISTANCE = 0.69
#: failed rides allowed on the random paths (the paper: none in 525 rides)
PAPER_RANDOM_FAILURES = 0
#: the paper's 21 speeds, 2..7 m/s in 0.25 m/s steps
PAPER_SPEEDS = tuple(DEFAULT_SPEEDS)
#: random paths as docs/results.md rides them: 5 fresh part-4 paths per speed, 30 s each, path seed 0
RANDOM_RIDES = 5
RANDOM_SEED = 0
#: ``--quick``: three speeds, one random ride each (a check that everything runs, not a result)
QUICK_SPEEDS = (2.0, 4.5, 7.0)
QUICK_RANDOM_RIDES = 1
#: validated snapshots are first screened on the benchmark path at the plan's lowest and highest
#: speeds (where the agents seen so far fall or ride furthest from the path), this many per sweep
SCREEN_CHUNK = 8
#: file names of the trainer's validated snapshots (``train --keep-validated``)
VALIDATED_DIR = "validated"
_SNAPSHOT = re.compile(r"step-(\d+)\.pt$")

#: optimistic rates for the budget check (faster than anything measured on 2 cores, so that only
#: budgets that cannot be met are refused): env steps/s of training collection summed over the
#: workers, SAC updates/s, env steps/s of a validation ride (one env in the main process)
BUDGET_COLLECT_STEPS_PER_S = 1500.0
BUDGET_UPDATES_PER_S = 250.0
BUDGET_VALIDATION_STEPS_PER_S = 1000.0


@dataclass(frozen=True)
class EvaluationPlan:
    """Which rides an agent is judged on: the benchmark path once around at ``speeds`` (m/s) and
    ``random_rides`` random paths per speed (30 s, path seed ``random_seed``); with ``symmetrize``
    the agents ride mirror-symmetrised (``evaluation.symmetry.MirrorSymmetricPolicy``, as
    ``whipple-rl export --symmetrize`` ships them), baselines as they are."""

    name: str = "paper"
    speeds: tuple = PAPER_SPEEDS
    random_rides: int = RANDOM_RIDES
    random_seed: int = RANDOM_SEED
    symmetrize: bool = False

    def __post_init__(self) -> None:
        if not self.speeds:
            raise ValueError("an evaluation plan needs at least one speed")
        if int(self.random_rides) < 0:
            raise ValueError(f"random_rides must be >= 0, got {self.random_rides!r}")

    @classmethod
    def paper(cls, symmetrize: bool = False) -> "EvaluationPlan":
        """The paper's 21 speeds, 5 random rides per speed (docs/results.md)."""
        return cls(symmetrize=bool(symmetrize))

    @classmethod
    def quick(cls, symmetrize: bool = False) -> "EvaluationPlan":
        """Three speeds, one random ride each."""
        return cls(name="quick", speeds=QUICK_SPEEDS, random_rides=QUICK_RANDOM_RIDES, symmetrize=bool(symmetrize))

    def as_dict(self) -> dict:
        d = asdict(self)
        d["speeds"] = [float(v) for v in self.speeds]
        return d


@dataclass(frozen=True)
class PaperVerdict:
    """Whether one agent's rides meet the paper, and what missed (one text per miss)."""

    meets: bool
    misses: tuple = ()
    benchmark_failures: int = 0
    random_failures: int = 0
    worst_mean_distance: float | None = None   # benchmark path, over the speeds (m)
    worst_max_distance: float | None = None    # benchmark path, over the speeds (m)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["misses"] = list(self.misses)
        return d


def paper_verdict(rows: Iterable[Mapping], speeds: Sequence[float] = PAPER_SPEEDS,
                  mean_limit: float = PAPER_MEAN_DISTANCE, max_limit: float = PAPER_MAX_DISTANCE,
                  random_failures_allowed: int = PAPER_RANDOM_FAILURES, need_random: bool = True) -> PaperVerdict:
    """Judge one agent's sweep rows (``{"path", "speed", "mean_distance", "max_distance", "failed"}``).

    It meets the paper when at every speed of ``speeds`` (m/s) there is a benchmark row that did
    not fail, with mean distance <= ``mean_limit`` and max distance <= ``max_limit`` (m), and at
    most ``random_failures_allowed`` random-path rows failed. ``need_random``: without random rows
    the agent does not meet the paper (False: judge the benchmark path alone, e.g. to screen).
    """
    rows = list(rows)
    bench = {round(float(r["speed"]), 6): r for r in rows if r["path"] == "benchmark"}
    rand = [r for r in rows if r["path"] == "random"]
    misses = []
    means, maxes = [], []
    fails = 0
    for v in speeds:
        r = bench.get(round(float(v), 6))
        if r is None:
            misses.append(f"{float(v):g} m/s: no benchmark ride")
            continue
        mean_d, max_d = float(r["mean_distance"]), float(r["max_distance"])
        means.append(mean_d)
        maxes.append(max_d)
        if bool(r["failed"]):
            fails += 1
            misses.append(f"{float(v):g} m/s: failed ({r.get('failure_reason') or 'failure'})")
            continue
        if not mean_d <= mean_limit:
            misses.append(f"{float(v):g} m/s: mean distance {mean_d:.4f} m > {mean_limit:g} m")
        if not max_d <= max_limit:
            misses.append(f"{float(v):g} m/s: max distance {max_d:.4f} m > {max_limit:g} m")
    random_fails = sum(bool(r["failed"]) for r in rand)
    if need_random and not rand:
        misses.append("no random-path rides")
    if random_fails > random_failures_allowed:
        misses.append(f"random paths: {random_fails} of {len(rand)} rides failed")
    return PaperVerdict(meets=not misses, misses=tuple(misses), benchmark_failures=fails,
                        random_failures=random_fails, worst_mean_distance=max(means) if means else None,
                        worst_max_distance=max(maxes) if maxes else None)


def per_speed(rows: Iterable[Mapping], path: str) -> list[dict]:
    """T(v) of one agent on one path kind: per speed (m/s) the mean over its rides of the mean
    distance (m; failed rides included up to their failure), the max distance (m), rides and failures."""
    by: dict[float, list[Mapping]] = {}
    for r in rows:
        if r["path"] == path:
            by.setdefault(float(r["speed"]), []).append(r)
    out = []
    for v in sorted(by):
        rs = by[v]
        out.append({"speed": v, "mean_distance": _round(sum(float(r["mean_distance"]) for r in rs) / len(rs)),
                    "max_distance": _round(max(float(r["max_distance"]) for r in rs)),
                    "rides": len(rs), "failures": int(sum(bool(r["failed"]) for r in rs))})
    return out


def _round(x: float | None, digits: int = 6) -> float | None:
    if x is None or not math.isfinite(float(x)):
        return None
    return round(float(x), digits)


# -- rides ---------------------------------------------------------------------------------------
def evaluate_policy(policy, label: str, plan: EvaluationPlan, paths: Sequence[str] = ("benchmark", "random"),
                    speeds: Sequence[float] | None = None, settings: str | None = None,
                    workers: int | None = None, progress: bool | Callable = False,
                    symmetrize: bool | None = None) -> list[dict]:
    """Sweep rows (JSON-ready) of one policy (a ``load_policy`` spec) on the plan's rides
    (``sweeps.sweep``: benchmark path once around, random paths of ``plan.random_seed``).
    settings: the env settings (default: the policy's own; a baseline is built for them).
    symmetrize: ride it mirror-symmetrised (default: ``plan.symmetrize``; pass False for a baseline)."""
    from whipple_rl.evaluation.sweeps import rows_without_results, sweep

    paths = [p for p in paths if p != "random" or plan.random_rides > 0]
    sym = plan.symmetrize if symmetrize is None else symmetrize
    rows = sweep(_as_ridden([policy], sym), list(speeds if speeds is not None else plan.speeds), paths, labels=[label],
                 seed=plan.random_seed, n_random=max(1, plan.random_rides), settings=settings, workers=workers,
                 progress=progress)
    return rows_without_results(rows)


def _as_ridden(specs: Sequence, symmetrize: bool) -> list:
    """The policies as a sweep rides them: the specs themselves, or their mirror-symmetrised form."""
    if not symmetrize:
        return list(specs)
    from whipple_rl.evaluation.policies import load_policy
    from whipple_rl.evaluation.symmetry import MirrorSymmetricPolicy

    return [MirrorSymmetricPolicy(load_policy(p)) for p in specs]


def validated_snapshots(run_dir: str | Path) -> list[tuple[int, Path]]:
    """(learning step, file) of the run's ``validated/step-NNNNNNNNN.pt`` snapshots, by step."""
    folder = Path(run_dir) / VALIDATED_DIR
    out = []
    if folder.is_dir():
        for f in folder.glob("step-*.pt"):
            m = _SNAPSHOT.search(f.name)
            if m:
                out.append((int(m.group(1)), f))
    return sorted(out)


def first_meeting_snapshot(snapshots: Sequence[tuple[int, Path]], plan: EvaluationPlan,
                           cache: dict | None = None, workers: int | None = None,
                           say: Callable[[str], None] = print,
                           on_result: Callable[[dict], None] | None = None) -> dict | None:
    """The first snapshot (by step) that meets the paper on ``plan``, or None.

    Cheap rejections first: snapshots are screened in chunks of ``SCREEN_CHUNK`` on the benchmark
    path at the plan's lowest and highest speeds; those that pass are ridden on the whole plan in step order
    until one meets the paper. ``cache``: file name -> earlier result (``{"step", "screen",
    "verdict"}``), filled in place and handed to ``on_result`` after each decision, so an
    interrupted search goes on where it stopped. Returns ``{"step", "file", "verdict", "T_benchmark",
    "T_random"}`` of the agent found.
    """
    cache = {} if cache is None else cache
    ends = sorted({min(float(v) for v in plan.speeds), max(float(v) for v in plan.speeds)})
    todo = list(snapshots)
    for start in range(0, len(todo), SCREEN_CHUNK):
        chunk = todo[start:start + SCREEN_CHUNK]
        unscreened = [(s, f) for s, f in chunk if f.name not in cache]
        if unscreened:
            say(f"  screening snapshots {start + 1}-{start + len(chunk)} of {len(todo)} "
                f"(benchmark path at {' and '.join(f'{v:g}' for v in ends)} m/s)")
            from whipple_rl.evaluation.sweeps import rows_without_results, sweep

            rows = rows_without_results(sweep(_as_ridden([str(f) for _, f in unscreened], plan.symmetrize),
                                              ends, ["benchmark"],
                                              labels=[f.name for _, f in unscreened], workers=workers))
            for s, f in unscreened:
                mine = [r for r in rows if r["policy"] == f.name]
                v = paper_verdict(mine, speeds=ends, need_random=False)
                cache[f.name] = {"step": s, "screen": v.meets, "verdict": None if v.meets else v.as_dict()}
            if on_result:
                on_result(cache)
        for s, f in chunk:
            entry = cache[f.name]
            if not entry["screen"]:
                continue
            if entry.get("verdict") is None:
                say(f"  snapshot at step {s:,} passed the screen: riding the whole plan")
                rows = evaluate_policy(str(f), f.name, plan, workers=workers)
                v = paper_verdict(rows, plan.speeds, need_random=plan.random_rides > 0)
                entry.update(verdict=v.as_dict(), T_benchmark=per_speed(rows, "benchmark"),
                             T_random=per_speed(rows, "random"))
                if on_result:
                    on_result(cache)
            if entry["verdict"]["meets"]:
                return {"step": s, "file": str(f), "verdict": entry["verdict"],
                        "T_benchmark": entry.get("T_benchmark"), "T_random": entry.get("T_random")}
    return None


# -- times and budgets -------------------------------------------------------------------------
def minutes_at_step(summary: Mapping, step: int | None) -> tuple[float | None, bool]:
    """(run minutes at learning ``step``, approximate?) from a run's summary.json.

    Exact when the validation at that step records ``wall_seconds``; otherwise ``step`` times the
    run's mean seconds per step (``wall_seconds / steps``), marked approximate. (None, False) for
    ``step`` None."""
    if step is None:
        return None, False
    for v in summary.get("validations") or []:
        if int(v.get("step", -1)) == int(step) and v.get("wall_seconds") is not None:
            return round(float(v["wall_seconds"]) / 60.0, 3), False
    steps, wall = int(summary.get("steps") or 0), float(summary.get("wall_seconds") or 0.0)
    if steps <= 0:
        return None, True
    return round(int(step) * wall / steps / 60.0, 3), True


def validation_curve(summary: Mapping) -> dict:
    """Validation mean errors over run minutes: ``{"minutes", "mean_error", "part", "approximate"}``
    (minutes from ``minutes_at_step``; approximate when any of them is)."""
    minutes, errors, parts, approx = [], [], [], False
    for v in summary.get("validations") or []:
        m, a = minutes_at_step(summary, int(v["step"]))
        if m is None:
            continue
        approx = approx or a
        minutes.append(m)
        errors.append(float(v["mean_error"]))
        parts.append(int(v.get("part", 0)))
    return {"minutes": minutes, "mean_error": errors, "part": parts, "approximate": approx}


def minimum_budget(init_random_frames: int, min_gap: int, utd: float, val_rides: int,
                   val_ride_steps: int) -> tuple[int, float]:
    """(least learning steps, least run seconds) a benchmark budget must allow: the random steps
    before learning plus one validation gap of learning, and, in time, those steps and their
    updates plus one full validation, at the optimistic ``BUDGET_*`` rates."""
    steps = int(init_random_frames) + int(min_gap)
    seconds = (steps / BUDGET_COLLECT_STEPS_PER_S + int(min_gap) * float(utd) / BUDGET_UPDATES_PER_S
               + int(val_rides) * int(val_ride_steps) / BUDGET_VALIDATION_STEPS_PER_S)
    return steps, seconds


def check_budget(minutes: float | None, steps: int | None, init_random_frames: int, min_gap: int, utd: float,
                 val_rides: int, val_ride_steps: int) -> None:
    """``ValueError`` unless exactly one of ``minutes`` (run minutes per seed) and ``steps`` (learning
    steps per seed) is given and it allows what ``minimum_budget`` asks for."""
    if (minutes is None) == (steps is None):
        raise ValueError("give exactly one budget: --minutes (run minutes per seed) or --steps (learning steps per seed)")
    least_steps, least_seconds = minimum_budget(init_random_frames, min_gap, utd, val_rides, val_ride_steps)
    if steps is not None:
        if int(steps) < least_steps:
            raise ValueError(f"--steps {steps} cannot be met: a run needs at least {least_steps} learning steps "
                             f"({init_random_frames} random steps before learning (init_random_frames) plus one "
                             f"validation gap of {min_gap} (min_gap))")
        return
    if not (math.isfinite(float(minutes)) and float(minutes) * 60.0 >= least_seconds):
        raise ValueError(f"--minutes {minutes} cannot be met: even at optimistic rates a run needs "
                         f"{least_seconds / 60.0:.2f} minutes for its {least_steps} first steps "
                         f"({init_random_frames} random + a validation gap of {min_gap}) and one validation "
                         f"({val_rides} rides of {val_ride_steps} steps)")


# -- one run's record ---------------------------------------------------------------------------
def read_summary(run_dir: str | Path) -> dict:
    """The run's summary.json (``FileNotFoundError`` naming the folder when there is none)."""
    p = Path(run_dir) / "summary.json"
    if not p.is_file():
        raise FileNotFoundError(f"run folder {str(run_dir)!r} has no summary.json (not trained yet?)")
    return json.loads(p.read_text())


def run_record(run_dir: str | Path, evaluation: Mapping, plan: EvaluationPlan, budget: Mapping | None = None) -> dict:
    """One seed's entry of learning.json from its run folder and its evaluation.

    evaluation: ``{"deployed": {"steps", "rows"}, "first_meeting": None | {"step", "source", ...}}``
    as ``benchmarks/learning.py`` stores it (``rows``: the deployed agent's sweep rows on the plan).
    """
    s = read_summary(run_dir)
    end = s.get("steps_to_curriculum_end")
    end_min, end_approx = minutes_at_step(s, end)
    dep = evaluation.get("deployed") or {}
    rows = dep.get("rows") or []
    verdict = paper_verdict(rows, plan.speeds, need_random=plan.random_rides > 0) if rows else None
    first = evaluation.get("first_meeting")
    first_out = None
    if first is not None:
        fm, fa = minutes_at_step(s, first.get("step"))
        first_out = {"source": first.get("source"), "steps": first.get("step"), "minutes": fm,
                     "minutes_approximate": fa, "file": first.get("file")}
    bench = per_speed(rows, "benchmark")
    rand = per_speed(rows, "random")
    wall = float(s.get("wall_seconds") or 0.0)
    return {
        "run": str(run_dir), "seed": s.get("seed"), "settings": s.get("settings"), "preset": s.get("preset"),
        "status": s.get("status"), "budget": dict(budget or {}),
        "steps": s.get("steps"), "minutes": round(wall / 60.0, 3), "updates": s.get("updates"),
        "curriculum_complete": bool(s.get("curriculum_complete")), "curriculum_part": s.get("curriculum_part"),
        "curriculum_end": {"steps": end, "minutes": end_min, "minutes_approximate": end_approx},
        "first_meeting_paper": first_out,
        "deployed": {"steps": dep.get("steps"), "kind": (s.get("deployed") or {}).get("deployed_kind"),
                     "validation_error": (s.get("deployed") or {}).get("validation_error"),
                     "meets_paper": None if verdict is None else verdict.meets,
                     "verdict": None if verdict is None else verdict.as_dict(),
                     "T_benchmark": bench, "T_random": rand,
                     "benchmark_failures": sum(r["failures"] for r in bench),
                     "random_failures": sum(r["failures"] for r in rand),
                     "random_rides": sum(r["rides"] for r in rand)},
        # summary.json's rates are those of the run's last session (since its last start or resume);
        # the *_run rates are the whole run's (validations and waits included)
        "env_steps_per_s": s.get("env_steps_per_s"), "updates_per_s": s.get("updates_per_s"),
        "env_steps_per_s_run": _round(int(s.get("steps") or 0) / wall, 3) if wall > 0 else None,
        "updates_per_s_run": _round(int(s.get("updates") or 0) / wall, 3) if wall > 0 else None,
        "profile_seconds": s.get("profile_seconds"), "validations": len(s.get("validations") or []),
        "validation_curve": validation_curve(s),
    }


def assemble(records: Sequence[Mapping], plan: EvaluationPlan, config: Mapping,
             baseline: Mapping | None = None) -> dict:
    """learning.json: the benchmark's config, the thresholds, the baseline's T(v) and one record per seed."""
    met = [r for r in records if r.get("first_meeting_paper") is not None]
    return {
        "config": dict(config), "evaluation": plan.as_dict(),
        "thresholds": {"benchmark_mean_distance_m": PAPER_MEAN_DISTANCE,
                       "benchmark_max_distance_m": PAPER_MAX_DISTANCE,
                       "random_failures": PAPER_RANDOM_FAILURES},
        "baseline": dict(baseline) if baseline else None,
        "seeds": list(records),
        "summary": {"seeds": len(records), "seeds_meeting_paper": len(met),
                    "seeds_curriculum_complete": sum(bool(r.get("curriculum_complete")) for r in records)},
    }


def markdown_table(data: Mapping) -> str:
    """One row per seed of learning.json ``data`` as a Markdown table (for docs/results.md): steps and
    minutes to the curriculum's end and to the first agent at the paper's level (``~``: approximate
    minutes), the deployed agent's worst mean and max distance on the benchmark path (m), its failed
    rides, and the rates."""
    def when(d):
        if not d or d.get("steps") is None:
            return "-"
        m = d.get("minutes")
        return f"{d['steps']:,} ({'~' if d.get('minutes_approximate') else ''}{m:.1f} min)" if m is not None \
            else f"{d['steps']:,}"

    def worst(points, key):
        vals = [p[key] for p in points if p.get(key) is not None]
        return f"{max(vals):.3f}" if vals else "-"

    lines = ["| seed | run | curriculum end | first agent at the paper's level | deployed: worst mean / max "
             "distance, benchmark (m) | failed rides: benchmark, random | env steps/s, updates/s |",
             "|---|---|---|---|---|---|---|"]
    for r in data.get("seeds", []):
        dep = r["deployed"]
        first = r.get("first_meeting_paper")
        src = f" ({first['source']})" if first else ""
        lines.append(
            f"| {r['seed']} | {r['steps']:,} steps, {r['minutes']:.1f} min | {when(r['curriculum_end'])} | "
            f"{when(first)}{src} | {worst(dep['T_benchmark'], 'mean_distance')} / "
            f"{worst(dep['T_benchmark'], 'max_distance')} | {dep['benchmark_failures']}/{len(dep['T_benchmark'])}, "
            f"{dep['random_failures']}/{dep['random_rides']} | "
            f"{r.get('env_steps_per_s_run') or 0:.0f}, {r.get('updates_per_s_run') or 0:.0f} |")
    return "\n".join(lines)


# -- figures ----------------------------------------------------------------------------------
def plot_T_per_seed(records: Sequence[Mapping], baseline: Mapping | None, out_dir: str | Path) -> list[Path]:
    """T(v) per seed's deployed agent beside the baseline, one PNG per path kind
    (``figures.plot_T_over_speed``); on the benchmark path with the paper's 0.09 m as a title note."""
    from whipple_rl.evaluation.figures import plot_T_over_speed

    rows = []
    for r in records:
        for path in ("benchmark", "random"):
            for p in r["deployed"]["T_" + path]:
                rows.append({"path": path, "speed": p["speed"], "policy": f"seed {r['seed']}",
                             "mean_distance": p["mean_distance"] if p["mean_distance"] is not None else math.nan,
                             "max_distance": p["max_distance"] if p["max_distance"] is not None else math.nan,
                             "failed": p["failures"] > 0})
    if baseline:
        for path in ("benchmark", "random"):
            for p in baseline.get("T_" + path, []):
                rows.append({"path": path, "speed": p["speed"], "policy": baseline.get("label", "lqr"),
                             "mean_distance": p["mean_distance"], "max_distance": p["max_distance"],
                             "failed": p["failures"] > 0})
    out = []
    for path in ("benchmark", "random"):
        mine = [r for r in rows if r["path"] == path]
        if mine:
            note = f" (paper's best agent: mean <= {PAPER_MEAN_DISTANCE} m)" if path == "benchmark" else ""
            out.append(plot_T_over_speed(mine, Path(out_dir) / f"T_{path}.png", path_kind=path,
                                         title=f"T(v) on the {path} path{'s' if path == 'random' else ''}{note}"))
    return out


def plot_validation_over_minutes(records: Sequence[Mapping], out: str | Path) -> Path:
    """Validation mean error (the paper's e, log scale) over run minutes, one curve per seed; the
    minutes are marked approximate in the axis label when any of them is."""
    from whipple_rl.evaluation.figures import _plt, _save

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    approx = False
    for i, r in enumerate(records):
        c = r["validation_curve"]
        approx = approx or c["approximate"]
        if c["minutes"]:
            ax.plot(c["minutes"], [max(e, 1e-4) for e in c["mean_error"]], ".-", color=f"C{i % 10}", lw=0.8,
                    ms=3, label=f"seed {r['seed']}")
        end = r["curriculum_end"]["minutes"]
        if end is not None:
            ax.axvline(end, color=f"C{i % 10}", ls=":", lw=1)
        first = r.get("first_meeting_paper")
        if first and first.get("minutes") is not None:
            ax.axvline(first["minutes"], color=f"C{i % 10}", ls="--", lw=1)
    if not any(r["validation_curve"]["minutes"] for r in records):
        ax.text(0.5, 0.5, "no validations yet", transform=ax.transAxes, ha="center", va="center")
    ax.set_yscale("log")
    ax.set_xlabel("run time (min)" + (", approximate: step x mean time per step" if approx else ""))
    ax.set_ylabel("validation mean error e")
    ax.set_title("Validation error e (mean distance / 3.5 m); dotted: curriculum end,\n"
                 "dashed: first agent at the paper's level", fontsize=10)
    ax.grid(alpha=0.3)
    if any(r["validation_curve"]["minutes"] for r in records):
        ax.legend(fontsize=8)
    return _save(fig, out)


__all__ = [
    "EvaluationPlan", "PAPER_MAX_DISTANCE", "PAPER_MEAN_DISTANCE", "PAPER_RANDOM_FAILURES", "PAPER_SPEEDS",
    "PaperVerdict", "assemble", "check_budget", "evaluate_policy", "first_meeting_snapshot", "markdown_table",
    "minimum_budget",
    "minutes_at_step", "paper_verdict", "per_speed", "plot_T_per_seed", "plot_validation_over_minutes",
    "read_summary", "run_record", "validated_snapshots", "validation_curve",
]
