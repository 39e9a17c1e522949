"""Speed sweeps: every policy at every speed on the benchmark path and on random paths.

Paper section 5.3: 21 speeds 2..7 m/s in 0.25 m/s steps; random paths of the training family
(curriculum part 4) starting at the origin, a fresh path per ride, 30 s rides; the benchmark path
once around. The same random paths (seeded by ``seed``, speed index and repeat) are used for every
policy, so that agents are compared on equal terms. Rides run in a process pool.
"""
from __future__ import annotations

import math
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from whipple_rl.evaluation.metrics import DEFAULT_SPEEDS, check_speed

PATH_KINDS = ("benchmark", "random")
#: duration of a ride on a random path (s)
RANDOM_DURATION = 30.0


@dataclass(frozen=True)
class RideJob:
    """One ride of a sweep; ``policy`` is a spec string (loaded in the worker) or a picklable policy."""

    policy: Any
    label: str
    path: str            # "benchmark" or "random"
    speed: float
    seed: int = 0        # random paths: seed of the path
    repeat: int = 0
    settings: str | None = None
    duration: float | None = None
    keep_result: bool = False


def parse_path_kinds(text: str | Sequence[str]) -> list[str]:
    """``"benchmark,random"`` -> ``["benchmark", "random"]``; ``ValueError`` for anything else."""
    items = [p.strip() for p in (text.split(",") if isinstance(text, str) else text)]
    if not items or any(p not in PATH_KINDS for p in items):
        raise ValueError(f"paths: expected a comma list of {', '.join(PATH_KINDS)}, got {text!r}")
    return list(dict.fromkeys(items))


def random_eval_path(seed: int, speed_index: int = 0, repeat: int = 0, duration: float = RANDOM_DURATION,
                     max_speed: float = 7.0):
    """A random path of the last curriculum part starting at the origin, heading along +x.

    Seeded by (seed, speed_index, repeat); long enough for ``duration`` s at ``max_speed`` plus the preview.
    """
    from whipple_rl.paths import random_path

    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(speed_index), int(repeat)]))
    min_length = duration * max_speed + 5.0 * max_speed * 0.4 + 10.0
    return random_path(rng, part=4, start=(0.0, 0.0), heading=0.0, min_length=min_length, heading_tolerance=0.0)


_POLICY_CACHE: dict[str, Any] = {}


def worker_policy(policy, settings: str):
    """``load_policy(policy, settings=settings)``, loaded once per process for a policy named by a
    string (ride processes ride many jobs of the same policy)."""
    from whipple_rl.evaluation.policies import load_policy

    if isinstance(policy, str):
        key = f"{policy}|{settings}"
        if key not in _POLICY_CACHE:
            _POLICY_CACHE[key] = load_policy(policy, settings=settings)
        return _POLICY_CACHE[key]
    return load_policy(policy, settings=settings)


def run_job(job: RideJob, speed_index: int = 0, on_steps=None) -> dict:
    """Ride one job; returns its result row (with ``"result"``: the RideResult when ``keep_result``).

    A benchmark row also has ``"segments"``: segment name -> its mean and max distance (m; NaN when
    the ride ended before it), time share and distance share (``RideResult.segment_metrics``).

    on_steps: progress callback, see :func:`~whipple_rl.evaluation.rides.ride`.
    """
    from whipple_rl.evaluation.rides import ride
    from whipple_rl.paths import benchmark_path

    policy = worker_policy(job.policy, job.settings)
    if job.path == "benchmark":
        path = benchmark_path()
        duration = job.duration
    else:
        duration = job.duration if job.duration is not None else RANDOM_DURATION
        path = random_eval_path(job.seed, speed_index, job.repeat, duration=duration,
                                max_speed=max(7.0, job.speed))
    result = ride(policy, path, job.speed, duration=duration, settings=job.settings, label=job.label,
                  path_name=job.path, on_steps=on_steps)
    row = {"path": job.path, "speed": job.speed, "policy": job.label, "mean_distance": result.mean_distance,
           "max_distance": result.max_distance, "failed": result.failed,
           "failure_reason": result.failure_reason, "steps": result.steps, "ride_time_s": float(result.t[-1]),
           "completed": result.completed, "wall_time_s": result.wall_time_s, "settings": result.settings}
    if job.path == "random":
        row.update(path_seed=job.seed, path_index=speed_index, repeat=job.repeat)
    else:   # where on the benchmark path the distance comes from (RideResult.segment_metrics)
        row["segments"] = {m.segment: {"mean_distance": m.mean_distance, "max_distance": m.max_distance,
                                       "time_share": m.time_share, "distance_share": m.distance_share}
                           for m in result.segment_metrics()}
    if job.keep_result:
        row["result"] = result
    return row


# progress of rides in worker processes: control steps made, sent through a queue
_PROGRESS_QUEUE = None


def _send_steps(n: int) -> None:
    if _PROGRESS_QUEUE is not None:
        _PROGRESS_QUEUE.put(int(n))


def _run_indexed(args):
    job, speed_index = args
    return run_job(job, speed_index, on_steps=_send_steps if _PROGRESS_QUEUE is not None else None)


def init_ride_worker(queue=None) -> None:
    """Initializer of a ride pool's worker process (the sweeps' and the robustness suite's): SIGINT and
    SIGTERM ignored (a stop to the process group stops the pool in the main process, not a ride), one
    torch and OpenMP thread, matplotlib's Agg backend; ``queue`` (optional) takes the control steps the
    worker's rides make, for the main process's progress bar."""
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = queue
    for signum in (signal.SIGINT, signal.SIGTERM):   # a stop to the process group stops the sweep in the
        signal.signal(signum, signal.SIG_IGN)          # main process, not a ride
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def expected_steps(job: RideJob, benchmark_length: float | None = None) -> int:
    """Control steps a job takes if the bicycle does not fail (for progress bars and scheduling)."""
    if job.path == "benchmark" and job.duration is None:
        if benchmark_length is None:
            from whipple_rl.paths import benchmark_path

            benchmark_length = benchmark_path().length
        return int(math.ceil(benchmark_length / job.speed / 0.05))
    return int(math.ceil((job.duration if job.duration is not None else RANDOM_DURATION) / 0.05))


def make_jobs(policies: Sequence[Any], speeds: Iterable[float] = DEFAULT_SPEEDS,
              paths: Sequence[str] = PATH_KINDS, labels: Sequence[str] | None = None, seed: int = 0,
              n_random: int = 1, settings: str | None = None, keep_results: bool = False,
              random_duration: float = RANDOM_DURATION,
              benchmark_duration: float | None = None) -> list[tuple[RideJob, int]]:
    """The (job, speed index) pairs of a sweep, in a stable order (policy, path, speed, repeat)."""
    speeds = [check_speed(v) for v in speeds]
    paths = parse_path_kinds(paths)
    if labels is None:
        labels = [p if isinstance(p, str) else (getattr(p, "source", "") or f"policy{i}") for i, p in
                  enumerate(policies)]
    if len(labels) != len(policies):
        raise ValueError("labels must have one entry per policy")
    if len(set(labels)) != len(labels):
        raise ValueError(f"policy labels must be unique, got {list(labels)}")
    if int(n_random) < 1:
        raise ValueError(f"n_random must be >= 1, got {n_random!r}")
    jobs = []
    for policy, label in zip(policies, labels):
        for kind in paths:
            for i, v in enumerate(speeds):
                repeats = range(int(n_random)) if kind == "random" else range(1)
                for r in repeats:
                    jobs.append((RideJob(policy=policy, label=str(label), path=kind, speed=v, seed=int(seed),
                                         repeat=r, settings=settings,
                                         duration=random_duration if kind == "random" else benchmark_duration,
                                         keep_result=keep_results), i))
    return jobs


def sweep(policies: Sequence[Any], speeds: Iterable[float] = DEFAULT_SPEEDS, paths: Sequence[str] = PATH_KINDS,
          labels: Sequence[str] | None = None, seed: int = 0, n_random: int = 1, settings: str | None = None,
          workers: int | None = None, progress: bool | Callable | None = None, keep_results: bool = False,
          random_duration: float = RANDOM_DURATION, benchmark_duration: float | None = None) -> list[dict]:
    """Ride every policy at every speed on every path kind; returns the result rows.

    policies: specs for ``load_policy`` (strings load once per worker) or policy objects (must pickle
    for ``workers > 1``). workers: processes (default: ``min(2, os.cpu_count())``; 1 = in this
    process). progress: True for a tqdm bar, or a callable called with each finished row.
    random_duration: s per random ride; benchmark_duration: s per benchmark ride (None: once around).
    Rows come back in the order of :func:`make_jobs`.
    """
    jobs = make_jobs(policies, speeds, paths, labels=labels, seed=seed, n_random=n_random, settings=settings,
                     keep_results=keep_results, random_duration=random_duration,
                     benchmark_duration=benchmark_duration)
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    workers = max(1, min(int(workers), len(jobs)))
    rows: list[dict | None] = [None] * len(jobs)
    bench_length = None
    if any(j.path == "benchmark" for j, _ in jobs):
        from whipple_rl.paths import benchmark_path

        bench_length = benchmark_path().length
    expected = [expected_steps(j, bench_length) for j, _ in jobs]
    bar = None
    if progress is True:
        from tqdm.auto import tqdm

        bar = tqdm(total=sum(expected), desc=f"{len(jobs)} rides", unit="step", unit_scale=True)
    counted = [0] * len(jobs)

    def steps_done(k: int, n: int) -> None:
        if bar is not None:
            n = max(0, min(n, expected[k] - counted[k]))   # a ride never counts past its expected steps
            counted[k] += n
            bar.update(n)

    def done(k: int) -> None:
        row = rows[k]
        if bar is not None:
            bar.update(expected[k] - counted[k])   # a failed ride ends early: count the rest
            counted[k] = expected[k]
            bar.set_postfix_str(f"{row['policy'][-20:]} {row['path']} {row['speed']:g} m/s")
        elif callable(progress):
            progress(row)

    try:
        if workers == 1:
            for k, job in enumerate(jobs):
                cb = (lambda n, k=k: steps_done(k, n)) if bar is not None else None
                rows[k] = run_job(job[0], job[1], on_steps=cb)
                done(k)
        else:
            import multiprocessing as mp
            from concurrent.futures import FIRST_COMPLETED, wait

            ctx = mp.get_context("spawn")
            queue = ctx.Queue() if bar is not None else None
            order = sorted(range(len(jobs)), key=lambda k: -expected[k])
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=init_ride_worker,
                                     initargs=(queue,)) as pool:
                futures = {pool.submit(_run_indexed, jobs[k]): k for k in order}
                pending = set(futures)
                total = sum(expected)
                try:
                    while pending:
                        finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
                        if queue is not None:   # steps made in the workers (capped at the total)
                            n = 0
                            while not queue.empty():
                                n += queue.get_nowait()
                            bar.update(max(0, min(n, total - bar.n)))
                        for fut in finished:
                            k = futures[fut]
                            rows[k] = fut.result()
                            if bar is not None:   # a failed ride ends early: count the steps it did not make
                                bar.update(max(0, min(expected[k] - int(rows[k]["steps"]), total - bar.n)))
                                bar.set_postfix_str(f"{rows[k]['policy'][-20:]} {rows[k]['path']} {rows[k]['speed']:g} m/s")
                            elif callable(progress):
                                progress(rows[k])
                except BaseException:
                    # stopped (Ctrl-C) or an error: no new ride starts; leaving the pool waits for
                    # the rides under way
                    for fut in futures:
                        fut.cancel()
                    raise
            if bar is not None:
                bar.update(max(0, sum(expected) - bar.n))
    finally:
        if bar is not None:
            bar.close()
    return [r for r in rows if r is not None]


def rows_without_results(rows: Iterable[dict]) -> list[dict]:
    """Rows with the ``"result"`` objects dropped (JSON-ready), floats rounded to 1e-6."""
    out = []
    for row in rows:
        clean = {}
        for k, v in row.items():
            if k == "result":
                continue
            if isinstance(v, float):
                v = round(v, 6) if math.isfinite(v) else None
            elif isinstance(v, (np.floating, np.integer, np.bool_)):
                v = v.item()
            clean[k] = v
        out.append(clean)
    return out
