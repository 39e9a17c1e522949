"""Benchmark section of ``whipple-rl bench``: throughput of the transformed env, one and two processes.

``env_steps_per_s``: ``make_env("prop")`` stepped with ``step_and_maybe_reset`` (what a collector does),
one process, constant steering action, speed 5 m/s, random paths (resets included).
``parallel_env_steps_per_s``: the same in a ``ParallelEnv`` with 2 workers (``make_parallel_env``, whose
parent sleeps between polls instead of spinning), total steps per second; in the full run also
``parallel_env_steps_per_s_spinning`` for TorchRL's stock ParallelEnv (its parent spin-polls).
Ratios: ``env_overhead_ratio`` = env_steps_per_s / control_steps_per_s (bicycle section, same run;
target >= 0.8) and ``parallel_speedup`` = parallel_env_steps_per_s / env_steps_per_s (target >= 1.6).
"""
from __future__ import annotations

import functools
import time
from typing import Optional

import torch

BENCH_SPEED = 5.0  # m/s, self-stable: the uncontrolled bicycle stays up, so rides are long


def _loop(env, n_steps: int, action: torch.Tensor) -> float:
    """Seconds for n_steps of step_and_maybe_reset after one warm-up reset and step."""
    td = env.reset()
    td.set("action", action.clone())
    _, td = env.step_and_maybe_reset(td)
    t0 = time.perf_counter()
    for _ in range(n_steps):
        td.set("action", action.clone())
        _, td = env.step_and_maybe_reset(td)
    return time.perf_counter() - t0


def measure_env(n_steps: int = 1000, settings: str = "prop", seed: int = 0) -> float:
    """Steps per second of the transformed env in this process."""
    from .factory import make_env

    env = make_env(settings, seed=seed, speed=BENCH_SPEED)
    try:
        dt = _loop(env, n_steps, torch.zeros(1))
    finally:
        env.close()
    return n_steps / dt


def measure_parallel(n_steps: int = 1000, num_workers: int = 2, settings: str = "prop", seed: int = 0,
                     polite: bool = True) -> float:
    """Total steps per second of a ParallelEnv(num_workers) of transformed envs (n_steps per worker);
    ``polite=False``: TorchRL's stock ParallelEnv."""
    from torchrl.envs import ParallelEnv

    from .factory import make_env
    from .parallel import PoliteParallelEnv

    cls = PoliteParallelEnv if polite else ParallelEnv
    penv = cls(num_workers, functools.partial(make_env, settings, speed=BENCH_SPEED), mp_start_method="fork")
    try:
        penv.set_seed(seed)
        dt = _loop(penv, n_steps, torch.zeros(num_workers, 1))
    finally:
        penv.close()
    return num_workers * n_steps / dt


def run(quick: bool = False, context: Optional[dict] = None) -> dict:
    """The envs section: env_steps_per_s, parallel_env_steps_per_s and their ratios."""
    torch.set_num_threads(1)
    n = 150 if quick else 1500
    single = measure_env(n)
    parallel = measure_parallel(n)
    out = {"env_steps_per_s": single, "parallel_env_steps_per_s": parallel,
           "parallel_speedup": parallel / single}
    if not quick:
        out["parallel_env_steps_per_s_spinning"] = measure_parallel(n, polite=False)
    control = (context or {}).get("control_steps_per_s")
    if control:
        out["env_overhead_ratio"] = single / float(control)
    return out
