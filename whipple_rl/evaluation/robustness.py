"""The robustness suite: every policy in ladders of perturbations, on the benchmark and random paths.

Six families (``FAMILIES``), each a ladder of severities (``Family.levels``; ``--quick`` keeps three,
``Family.quick``), plus the nominal ride as severity 0:

- ``noise``: Gaussian noise on the observation, ``severity`` x the per-feature table ``SENSOR_STD``;
- ``delay``: the steering set angle applied ``severity`` control steps (0.05 s each) late;
- ``actuator``: a steering drive ``severity`` times weaker: P and D divided by it and the torque
  limited to ``ACTUATOR_TORQUE_LIMIT / severity`` N m;
- ``bicycle``: other bicycles (``BICYCLE_LADDER``: a heavier rider, half the trail, smaller wheels,
  measured bicycles with rider);
- ``push``: lateral pushes on the rear frame, ``severity`` N s each (``PUSH_DURATION`` s long, at
  ``PUSH_TIMES`` s, alternating left and right);
- ``start``: rides that begin in a curve, and speeds outside the training range (``START_LADDER``).

:func:`run_suite` rides them (in worker processes) and returns one row per (family, level, policy):
``rides``, ``failed``, ``failures`` (per kind: roll, distance, solver, policy), ``mean_distance``
and ``max_distance`` (m, over the rides that did not fail). A ride that raises inside the
simulation counts as a failure of kind ``solver``. Build your own scenarios with
:mod:`whipple_rl.evaluation.scenarios` and pass them as ``scenarios={"mine": [...]}``.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from whipple_rl.evaluation.scenarios import (ActionDelay, BicycleChange, DriveChange, LateralPushes,
                                             ObservationNoise, Push, Scenario, StartChange, heavier_rider)

__all__ = ["FAMILIES", "Family", "RidePlan", "FULL_PLAN", "QUICK_PLAN", "RobustJob", "family_scenario",
           "make_jobs", "run_job", "run_suite", "job_key", "read_journal", "JOURNAL_NAME", "summarise",
           "FAILURE_KINDS", "plot_suite", "format_table"]

#: failure kinds counted per row
FAILURE_KINDS = ("roll", "distance", "solver", "policy")
#: steering torque limit (N m) of the actuator family at severity 1 (divided by the severity)
ACTUATOR_TORQUE_LIMIT = 4.0
#: the push family's moments (s after the start; left, right, left) and length of each push (s)
PUSH_TIMES = (3.0, 9.0, 15.0)
PUSH_DURATION = 0.2

#: the bicycle family's ladder: (label, change), severity = position in the list (1, 2, ...)
BICYCLE_LADDER = (
    ("rider +30 %", heavier_rider(1.3)),
    ("trail 0.04 m", BicycleChange(values={"trail": 0.04})),
    ("wheels -20 %", BicycleChange(factors={"r_R": 0.8, "r_F": 0.8})),
    ("Batavus Browser", BicycleChange(base="batavus_browser")),
    ("Batavus Stratos", BicycleChange(base="batavus_stratos")),
    ("Bianchi Pista", BicycleChange(base="bianchi_pista")),
    ("reversed fork (trail 0.18 m)", BicycleChange(base="yellow_reversed_fork")),
)
#: the start family's ladder: (label, change)
START_LADDER = (
    ("curve R 20 m", StartChange(curve_radius=20.0)),
    ("curve R 10 m", StartChange(curve_radius=10.0)),
    ("1.5 and 8 m/s", StartChange(speeds=(1.5, 8.0))),
    ("curve R 10 m, 1.5 and 8 m/s", StartChange(curve_radius=10.0, speeds=(1.5, 8.0))),
)


def _noise(s):
    return Scenario((ObservationNoise(scale=float(s)),), name=f"noise x{s:g}")


def _delay(s):
    return Scenario((ActionDelay(int(s)),), name=f"delay {int(s)} steps")


def _actuator(s):
    s = float(s)
    limit = ACTUATOR_TORQUE_LIMIT / s if s > 1.0 else None
    return Scenario((DriveChange(p_factor=1.0 / s, d_factor=1.0 / s, torque_limit=limit),), name=f"drive /{s:g}")


def _push(s):
    force = float(s) / PUSH_DURATION
    pushes = tuple(Push(time=t, force=force if i % 2 == 0 else -force, duration=PUSH_DURATION)
                   for i, t in enumerate(PUSH_TIMES))
    return Scenario((LateralPushes(pushes),), name=f"push {s:g} N s")


def _from_ladder(ladder, family):
    def make(s):
        label, change = ladder[int(s) - 1]
        return Scenario((change,), name=f"{family}: {label}")
    return make


@dataclass(frozen=True)
class Family:
    """A ladder of scenarios: ``make(severity)`` for severities in [low, high] (``integer``: whole
    numbers only); ``levels`` the full ladder, ``quick`` three of them; ``unit`` of the severity."""

    name: str
    description: str
    unit: str
    make: Callable[[float], Scenario]
    low: float
    high: float
    levels: tuple
    quick: tuple
    integer: bool = False
    labels: tuple = ()

    def scenario(self, severity: float) -> Scenario:
        """The scenario at ``severity``; ``ValueError`` outside [low, high]."""
        if isinstance(severity, bool) or not isinstance(severity, (int, float, np.integer, np.floating)) or \
                not math.isfinite(float(severity)):
            raise ValueError(f"{self.name}: severity must be a number, got {severity!r}")
        if not self.low <= float(severity) <= self.high or (self.integer and float(severity) != int(severity)):
            kind = "a whole number" if self.integer else "a number"
            raise ValueError(f"{self.name}: severity must be {kind} in [{self.low:g}, {self.high:g}] ({self.unit}), "
                             f"got {severity!r}")
        return self.make(severity)

    def label(self, severity: float) -> str:
        if self.labels:
            return self.labels[int(severity) - 1]
        unit = self.unit[:-1] if self.unit.endswith("steps") and float(severity) == 1.0 else self.unit
        return f"{severity:g} {unit}"


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("noise", "Gaussian noise on the observation, severity x SENSOR_STD", "x sensor std", _noise,
           0.0, 100.0, levels=(1.0, 2.0, 4.0, 8.0, 16.0), quick=(4.0, 8.0, 16.0)),
    Family("delay", "the action applied severity control steps (0.05 s) late", "steps", _delay,
           0, 20, levels=(1, 2, 3, 4), quick=(1, 2, 4), integer=True),
    Family("actuator", "steering drive severity times weaker: P, D / severity, torque limit "
           f"{ACTUATOR_TORQUE_LIMIT:g} N m / severity", "x weaker", _actuator,
           1.0, 100.0, levels=(1.5, 2.0, 3.0, 4.0, 8.0), quick=(2.0, 3.0, 4.0)),
    Family("bicycle", "other bicycles: " + "; ".join(lab for lab, _ in BICYCLE_LADDER), "level",
           _from_ladder(BICYCLE_LADDER, "bicycle"), 1, len(BICYCLE_LADDER),
           levels=tuple(range(1, len(BICYCLE_LADDER) + 1)), quick=(1, 4, 7), integer=True,
           labels=tuple(lab for lab, _ in BICYCLE_LADDER)),
    Family("push", f"lateral pushes of severity N s ({PUSH_DURATION:g} s long) at "
           f"{', '.join(f'{t:g}' for t in PUSH_TIMES)} s, alternating sides", "N s", _push,
           0.0, 500.0, levels=(20.0, 40.0, 80.0, 120.0, 160.0), quick=(40.0, 80.0, 160.0)),
    Family("start", "starts in a curve; speeds outside the training range", "level",
           _from_ladder(START_LADDER, "start"), 1, len(START_LADDER),
           levels=tuple(range(1, len(START_LADDER) + 1)), quick=(2, 3, 4), integer=True,
           labels=tuple(lab for lab, _ in START_LADDER)),
)}


def family_scenario(family: str, severity: float) -> Scenario:
    """The scenario of ``family`` at ``severity`` (``ValueError`` for an unknown family or a severity
    outside its range)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; valid: {', '.join(FAMILIES)}")
    return FAMILIES[family].scenario(severity)


@dataclass(frozen=True)
class RidePlan:
    """Which rides make one (scenario, policy) cell: the benchmark path at ``benchmark_speeds``
    (``benchmark_duration`` s, None: once around), random paths of the last curriculum part at
    ``random_speeds`` (``n_random`` each, ``random_duration`` s), or instead of both a user ``path``
    (a ``whipple_rl.paths.Path``) at ``benchmark_speeds``. A StartChange's speeds replace both lists."""

    benchmark_speeds: tuple = (3.0, 5.0, 7.0)
    random_speeds: tuple = (2.5, 4.0, 5.5, 7.0)
    n_random: int = 2
    benchmark_duration: float | None = None
    random_duration: float = 30.0
    seed: int = 0
    path: Any = field(default=None, compare=False)
    path_name: str = "path"


FULL_PLAN = RidePlan()
QUICK_PLAN = RidePlan(benchmark_speeds=(3.0,), random_speeds=(6.0,), n_random=1, benchmark_duration=20.0,
                      random_duration=20.0)


@dataclass(frozen=True)
class RobustJob:
    """One ride of the suite (picklable: runs in a worker)."""

    policy: Any
    label: str
    family: str
    level: int
    severity: float
    level_label: str
    scenario: Scenario
    path_kind: str          # "benchmark", "random" or "custom"
    speed: float
    duration: float | None
    ride_index: int         # seeds the noise: the same for every policy
    seed: int = 0
    repeat: int = 0
    speed_index: int = 0
    settings: str | None = None
    custom_path: Any = None
    path_name: str = ""


def make_jobs(policies: Sequence[Any], labels: Sequence[str], plan: RidePlan = FULL_PLAN,
              families: Sequence[str] | None = None, quick: bool = False,
              scenarios: dict | None = None, settings: str | None = None) -> list[RobustJob]:
    """The rides of the suite: the nominal cell, then every family's levels (``quick``: three), then
    ``scenarios`` (name -> list of Scenario: your own ladders), for every policy. Bad families and
    severities raise ``ValueError`` here, before any ride."""
    families = list(FAMILIES) if families is None else list(families)
    for name in families:
        if name not in FAMILIES:
            raise ValueError(f"unknown family {name!r}; valid: {', '.join(FAMILIES)}")
    cells = [("nominal", 0, 0.0, "nominal", Scenario())]
    for name in families:
        fam = FAMILIES[name]
        for k, sev in enumerate(fam.quick if quick else fam.levels, 1):
            cells.append((name, k, float(sev), fam.label(sev), fam.scenario(sev)))
    for name, ladder in (scenarios or {}).items():
        if name in families or name == "nominal":
            raise ValueError(f"scenario family name {name!r} is taken; choose another")
        for k, sc in enumerate(ladder, 1):
            if not isinstance(sc, Scenario):
                raise ValueError(f"scenarios[{name!r}][{k - 1}] must be a Scenario, got {sc!r}")
            cells.append((name, k, float(k), sc.name, sc))
    if len(set(labels)) != len(labels) or len(labels) != len(policies):
        raise ValueError(f"labels must be unique, one per policy, got {list(labels)}")
    jobs = []
    for policy, label in zip(policies, labels):
        for family, level, severity, level_label, sc in cells:
            ride_index = 0
            rides = []
            if plan.path is not None:
                for i, v in enumerate(sc.speeds(plan.benchmark_speeds)):
                    rides.append(("custom", v, plan.benchmark_duration, 0, i))
            else:
                for i, v in enumerate(sc.speeds(plan.benchmark_speeds)):
                    rides.append(("benchmark", v, plan.benchmark_duration, 0, i))
                for i, v in enumerate(sc.speeds(plan.random_speeds)):
                    for r in range(int(plan.n_random)):
                        rides.append(("random", v, plan.random_duration, r, i))
            for kind, v, duration, repeat, _ in rides:
                i = _speed_index(v)
                jobs.append(RobustJob(policy=policy, label=str(label), family=family, level=level, severity=severity,
                                      level_label=level_label, scenario=sc, path_kind=kind, speed=float(v),
                                      duration=duration, ride_index=ride_index, seed=plan.seed, repeat=repeat,
                                      speed_index=i, settings=settings, custom_path=plan.path,
                                      path_name=plan.path_name))
                ride_index += 1
    return jobs


def _speed_index(speed: float) -> int:
    """Index of ``speed`` on the 2..7 m/s grid of ``whipple-rl evaluate`` (nearest, clipped): a random
    ride at a speed uses the random path that ``evaluate`` rides at that speed (same seed, repeat)."""
    from whipple_rl.evaluation.metrics import DEFAULT_SPEEDS

    grid = np.asarray(DEFAULT_SPEEDS, dtype=float)
    return int(np.argmin(np.abs(grid - float(speed))))


def job_key(job: RobustJob) -> str:
    """What identifies a ride of the suite across runs, as a JSON string: every field of ``job`` but
    the policy object (the policy is named by its label; the scenario by its repr)."""
    return json.dumps([job.label, job.family, job.level, job.severity, job.level_label, repr(job.scenario),
                       job.path_kind, job.path_name, job.speed, job.duration, job.ride_index, job.seed, job.repeat,
                       job.speed_index, job.settings])


#: the journal's name in the output folder of ``whipple-rl robustness``
JOURNAL_NAME = "robustness-rides.jsonl"


def _journal_line(key: str, row: dict) -> str:
    """One ride of a journal: {"key": job_key, "row": the ride's row} as a JSON line (numpy scalars as
    numbers, NaN as NaN)."""
    return json.dumps({"key": key, "row": row},
                      default=lambda v: v.item() if hasattr(v, "item") else str(v)) + "\n"


def read_journal(path) -> dict[str, dict]:
    """The rides of a journal (``run_suite(journal=...)``): job key -> ride row. A missing file is
    empty; a line that does not parse (the last one, cut off by a stop) is skipped."""
    from pathlib import Path

    path = Path(path)
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    for line in path.read_text().splitlines():
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(entry, dict) and isinstance(entry.get("key"), str) and isinstance(entry.get("row"), dict):
            rows[entry["key"]] = entry["row"]
    return rows


# ---------------------------------------------------------------------------- one ride (in a worker)
_ENVS: dict[tuple, Any] = {}


def _env(settings: str, scenario: Scenario):
    """One env per (settings, bicycle, simulation config) in this process."""
    key = (settings, scenario.params, scenario.config)
    env = _ENVS.get(key)
    if env is None:
        from whipple_rl.envs import make_env

        env = make_env(settings, seed=0, initial_state="reference", max_episode_steps=math.inf,
                       params=scenario.params, config=scenario.config)
        _ENVS[key] = env
    return env


def _failure_kind(reason: str) -> str:
    if not reason:
        return ""
    return "policy" if reason.startswith("policy") else (reason if reason in FAILURE_KINDS else "solver")


def run_job(job: RobustJob) -> dict:
    """Ride one job; its row (``failure_kind`` "" when the ride did not fail)."""
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.evaluation.sweeps import random_eval_path, worker_policy
    from whipple_rl.paths import benchmark_path

    policy = worker_policy(job.policy, job.settings)
    settings = job.settings or policy.settings
    sc = job.scenario
    if job.path_kind == "benchmark":
        base = benchmark_path()
    elif job.path_kind == "random":
        base = random_eval_path(job.seed, job.speed_index, job.repeat, duration=job.duration,
                                max_speed=max(7.0, job.speed))
    else:
        base = job.custom_path
    path = sc.path(base)
    row = {"family": job.family, "level": job.level, "severity": job.severity, "level_label": job.level_label,
           "scenario": sc.name, "policy": job.label, "path": job.path_kind if job.path_kind != "custom" else job.path_name,
           "speed": job.speed, "repeat": job.repeat}
    start = time.perf_counter()
    try:
        env = _env(settings, sc)
        rng = np.random.default_rng(np.random.SeedSequence(
            [int(job.seed), sum(map(ord, job.family)), int(job.level), int(job.ride_index)]))
        wrapped = sc.wrap_policy(policy, sim=env.base_env.sim, control_period=sc.config.control_period, rng=rng)
        with warnings.catch_warnings(record=True) as caught:   # e.g. the LQR outside its speed schedule
            warnings.simplefilter("always")
            result = ride(wrapped, path, job.speed, duration=job.duration, settings=settings, label=job.label,
                          path_name=row["path"], env=env)
        row["warnings"] = len(caught)
        row["first_warning"] = str(caught[0].message)[:200] if caught else ""
    except Exception as exc:  # noqa: BLE001 - a ride the simulation cannot continue fails, the suite goes on
        row.update(failed=True, failure_kind="solver", message=f"{type(exc).__name__}: {exc}",
                   mean_distance=float("nan"), max_distance=float("nan"), steps=0, ride_time_s=0.0,
                   wall_time_s=time.perf_counter() - start)
        return row
    kind = _failure_kind(result.failure_reason)
    row.update(failed=bool(result.failed), failure_kind=kind, message=result.failure_reason,
               mean_distance=float(result.mean_distance), max_distance=float(result.max_distance),
               steps=int(result.steps), ride_time_s=float(result.t[-1]), wall_time_s=result.wall_time_s)
    return row


def _expected_steps(job: RobustJob) -> int:
    if job.duration is not None:
        return int(math.ceil(job.duration / 0.05))
    return int(math.ceil(330.0 / job.speed / 0.05))


# ---------------------------------------------------------------------------- the suite
def summarise(rides: Sequence[dict]) -> list[dict]:
    """One row per (family, level, policy) from the ride rows, in their first-seen order."""
    cells: dict[tuple, list[dict]] = {}
    for r in rides:
        cells.setdefault((r["family"], r["level"], r["policy"]), []).append(r)
    out = []
    for (family, level, policy), rows in cells.items():
        ok = [r for r in rows if not r["failed"]]
        means = [r["mean_distance"] for r in ok if math.isfinite(r["mean_distance"])]
        maxes = [r["max_distance"] for r in ok if math.isfinite(r["max_distance"])]
        failures = {k: sum(r["failure_kind"] == k for r in rows) for k in FAILURE_KINDS}
        out.append({"family": family, "level": level, "severity": rows[0]["severity"],
                    "level_label": rows[0]["level_label"], "scenario": rows[0]["scenario"], "policy": policy,
                    "rides": len(rows), "failed": sum(bool(r["failed"]) for r in rows), "failures": failures,
                    "mean_distance": float(np.mean(means)) if means else None,
                    "max_distance": float(np.max(maxes)) if maxes else None,
                    "ride_time_s": float(sum(r["ride_time_s"] for r in rows))})
    return out


def run_suite(policies: Sequence[Any], labels: Sequence[str] | None = None, quick: bool = False,
              plan: RidePlan | None = None, families: Sequence[str] | None = None, scenarios: dict | None = None,
              settings: str | None = None, workers: int | None = None, progress: bool = True,
              status_every_s: float | None = 60.0, journal=None, resume: bool = False) -> dict:
    """Ride the suite for ``policies`` (specs for ``load_policy`` or picklable policy objects).

    quick: three levels per family and ``QUICK_PLAN`` (unless ``plan`` is given). workers: processes
    (default ``min(2, cpu count)``; 1 rides in this process). progress: a tqdm bar over the rides;
    without it a status line on stderr (rides done, run time) at most every ``status_every_s`` seconds of run
    time and after the last ride (None: silent).

    journal: a file (JSON lines) that gets each ride's row as soon as the ride ends, so that a suite
    stopped by Ctrl-C, SIGTERM (through the CLI) or an error keeps every ride it finished; it is
    started afresh unless ``resume``. resume: rides already in ``journal`` (same policy label,
    family, level, scenario, path, speed, duration and seed: ``job_key``) are not ridden again but
    their rows reused, and the new rides are appended; so a stopped suite goes on where it stopped,
    and a policy added to an earlier suite rides alone. On a stop the rides under way in the workers
    finish and are kept, then the KeyboardInterrupt (or the error) propagates.

    Returns ``{"results": rows per cell, "rides": rows per ride, "wall_time_s", "quick", "families",
    "plan", "reused_rides"}`` (``reused_rides``: rows taken from the journal).
    """
    from whipple_rl.evaluation.policies import load_policy

    labels = list(labels) if labels is not None else [str(p) if isinstance(p, str) else
                                                      (getattr(p, "source", "") or f"policy{i}")
                                                      for i, p in enumerate(policies)]
    plan = plan if plan is not None else (QUICK_PLAN if quick else FULL_PLAN)
    jobs = make_jobs(policies, labels, plan, families=families, quick=quick, scenarios=scenarios, settings=settings)
    for p in policies:   # bad names and layouts fail here, before any ride
        load_policy(p, settings=settings)
    rows: list[dict | None] = [None] * len(jobs)
    keys = [job_key(job) for job in jobs]
    if journal is not None:
        from pathlib import Path

        journal = Path(journal)
        journal.parent.mkdir(parents=True, exist_ok=True)
        earlier = read_journal(journal) if resume else {}
        rows = [earlier.get(key) for key in keys]
        # written again without a line a stop may have cut off (the next ride goes on a line of its own)
        journal.write_text("".join(_journal_line(key, row) for key, row in earlier.items()))
    reused = sum(r is not None for r in rows)
    todo = [k for k in range(len(jobs)) if rows[k] is None]
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    workers = max(1, min(int(workers), len(todo)))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), initial=reused, desc="robustness", unit="ride")
    start = time.perf_counter()
    done, last_status = reused, start   # rides finished (reused ones included), time of the last status line

    def finished(k: int, row: dict) -> None:
        nonlocal done, last_status
        rows[k] = row
        if journal is not None:
            with journal.open("a") as f:
                f.write(_journal_line(keys[k], row))
        done += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{row['policy'][-16:]} {row['family']} {row['level_label'][:18]}")
        elif status_every_s is not None:
            now = time.perf_counter()
            if now - last_status >= status_every_s or done == len(jobs):
                last_status = now
                print(f"robustness: {done}/{len(jobs)} rides, {(now - start) / 60.0:.1f} min run time, last "
                      f"{row['policy'][-24:]} {row['family']} {row['level_label']}", file=sys.stderr, flush=True)

    try:
        if workers == 1 or len(todo) <= 1:
            for k in todo:
                finished(k, run_job(jobs[k]))
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor, as_completed

            from whipple_rl.evaluation.sweeps import init_ride_worker

            order = sorted(todo, key=lambda k: -_expected_steps(jobs[k]))
            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                     initializer=init_ride_worker) as pool:
                futures = {pool.submit(run_job, jobs[k]): k for k in order}
                try:
                    for fut in as_completed(futures):
                        finished(futures[fut], fut.result())
                except BaseException:
                    # stopped (or an error): no new rides; those under way finish and are kept. Each
                    # future is cancelled here (shutdown(cancel_futures=True) would cancel them in
                    # the pool's thread later, and as_completed is not woken by that)
                    for fut in futures:
                        fut.cancel()
                    running = [f for f in futures if not f.cancelled() and rows[futures[f]] is None]
                    if running:
                        print(f"robustness: stopping; the {len(running)} rides under way finish first (under a "
                              "minute each) and are kept", file=sys.stderr, flush=True)
                    for fut in as_completed(running):
                        if fut.exception() is None:
                            finished(futures[fut], fut.result())
                    raise
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    rides = [r for r in rows if r is not None]
    fams = {name: {"description": FAMILIES[name].description, "unit": FAMILIES[name].unit,
                   "levels": [{"level": k, "severity": float(s), "label": FAMILIES[name].label(s)}
                              for k, s in enumerate(FAMILIES[name].quick if quick else FAMILIES[name].levels, 1)]}
            for name in (families if families is not None else FAMILIES)}
    return {"results": summarise(rides), "rides": rides, "wall_time_s": wall, "quick": bool(quick),
            "families": fams, "policies": labels, "reused_rides": reused,
            "plan": {"benchmark_speeds": list(plan.benchmark_speeds), "random_speeds": list(plan.random_speeds),
                     "n_random": plan.n_random, "benchmark_duration_s": plan.benchmark_duration,
                     "random_duration_s": plan.random_duration, "seed": plan.seed,
                     "path": plan.path_name if plan.path is not None else None},
            "control_steps": int(sum(r["steps"] for r in rides))}


# ---------------------------------------------------------------------------- figures
def plot_suite(results: Sequence[dict], out, metric: str = "failure_rate", title: str | None = None):
    """One panel per family: ``metric`` ("failure_rate" or "mean_distance", m) over the levels (0 =
    nominal), one line per policy. Writes a PNG to ``out`` and returns its path."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if metric not in ("failure_rate", "mean_distance"):
        raise ValueError(f"metric must be 'failure_rate' or 'mean_distance', got {metric!r}")
    families = [f for f in dict.fromkeys(r["family"] for r in results) if f != "nominal"]
    policies = list(dict.fromkeys(r["policy"] for r in results))
    nominal = {r["policy"]: r for r in results if r["family"] == "nominal"}
    n = max(1, len(families))
    cols = min(3, n)
    nrows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False)

    def value(r):
        if r is None:
            return float("nan")
        if metric == "failure_rate":
            return r["failed"] / r["rides"] if r["rides"] else float("nan")
        return r["mean_distance"] if r["mean_distance"] is not None else float("nan")

    for ax, family in zip(axes.flat, families):
        rows = [r for r in results if r["family"] == family]
        levels = sorted({r["level"] for r in rows})
        ticks = ["nominal"] + [next(r["level_label"] for r in rows if r["level"] == lv) for lv in levels]
        for i, policy in enumerate(policies):
            ys = [value(nominal.get(policy))] + [
                value(next((r for r in rows if r["level"] == lv and r["policy"] == policy), None)) for lv in levels]
            ax.plot(range(len(ys)), ys, marker="o", color=f"C{i}", label=policy)
        ax.set_xticks(range(len(ticks)))
        ax.set_xticklabels(ticks, rotation=30, ha="right", fontsize=7)
        ax.set_title(family)
        ax.set_ylabel("failed rides (share)" if metric == "failure_rate" else "mean distance (m)")
        if metric == "failure_rate":
            ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(families):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title or ("failure rate" if metric == "failure_rate" else "mean distance over the rides that did not fail"))
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def format_table(results: Sequence[dict]) -> str:
    """The results as a Markdown table (distances in m)."""
    lines = ["| family | level | policy | rides | failed (roll/distance/solver) | mean distance m | max distance m |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        f = r["failures"]
        mean = "-" if r["mean_distance"] is None else f"{r['mean_distance']:.3f}"
        mx = "-" if r["max_distance"] is None else f"{r['max_distance']:.3f}"
        extra = f", policy {f['policy']}" if f.get("policy") else ""
        lines.append(f"| {r['family']} | {r['level_label']} | {r['policy']} | {r['rides']} | {r['failed']} "
                     f"({f['roll']}/{f['distance']}/{f['solver']}{extra}) | {mean} | {mx} |")
    return "\n".join(lines)
