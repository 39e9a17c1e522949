"""Benchmark section of ``whipple-rl bench``: throughput of the transformed env, one and two processes.

``env_steps_per_s``: ``make_env("prop")`` (every key) stepped with ``step_and_maybe_reset`` (what a
collector does), one process, speed 5 m/s, random paths of curriculum part 1, steered by a simple
lean controller that follows them (so rides are long, as with a trained agent; the policy's time is
not counted, resets are). ``env_sim_share``: the part of that time spent in ``BicycleSimulation.step``
(1 - wrapper overhead). ``env_sim_steps_per_s``: the bare simulation, balanced by the same controller,
measured in chunks alternating with the env's; each rate is its fastest chunk's (the machine may be
shared; the bicycle section does the same). ``env_vs_sim_ratio`` = env / bare simulation.
``env_overhead_ratio`` = env_steps_per_s / ``control_steps_per_s`` of the bicycle section (when that
section ran before this one; target >= 0.8).
``parallel_env_steps_per_s``: a ``PoliteParallelEnv`` of 2 workers (what ``make_parallel_env(2)``
gives: the parent naps, then yields; the workers spin on their pipe before blocking), total steps
per second of both workers; ``parallel_speedup`` = parallel / single (target >= 1.6);
full run only: ``env_training_keys_steps_per_s`` and ``parallel_env_training_keys_steps_per_s`` with
``keys=TRAINING_KEYS``, ``parallel_env_steps_per_s_blocking_workers`` with ``worker_spin_s=0``
(workers block on their pipe at once), ``parallel_env_steps_per_s_spinning`` for TorchRL's stock
ParallelEnv, ``parallel_env_steps_per_s_torchrl_copies`` with ``fast_copies=False`` (TorchRL's
``update_`` and ``clone`` for a step's data), ``parallel_env_steps_per_s_pinned`` with
``pin_workers=True`` (each worker on one CPU). Both runs: ``independent_env_steps_per_s``: two
processes that each step their own env at the same time with nothing between them, the ceiling of
any 2-worker ParallelEnv on this machine
(``independent_speedup`` = that / single: below 2 where the two processes slow each other down).
Every rate is its fastest chunk's (the machine may be shared; the bicycle section does the same).
"""
from __future__ import annotations

import functools
import time
from typing import Optional

import torch

BENCH_SPEED = 5.0  # m/s, self-stable: the uncontrolled bicycle stays up, so rides are long


def lean_steer(roll, roll_rate, lateral):
    """Steering set angle (rad) of a simple path follower: lean towards the preview point ``lateral``
    (t_P2, m, positive left) and steer into the lean. Works on floats and tensors."""
    clamp = torch.clamp if torch.is_tensor(roll) else (lambda x, a, b: min(b, max(a, x)))
    roll_ref = clamp(-0.1 * lateral, -0.3, 0.3)
    return clamp(-3.0 * (roll - roll_ref) - 0.5 * roll_rate, -1.2, 1.2)


def _policy(obs: torch.Tensor) -> torch.Tensor:
    """lean_steer on prop observations [x, y, cos, sin, roll, steer, thR, thF, roll_rate, ..., t_P0..4]."""
    return lean_steer(obs[..., 4:5], obs[..., 8:9], obs[..., 13:14])


class _Stepper:
    """Steps an env collector-style with the lean controller, continuing across calls; run() returns
    the seconds spent in ``step_and_maybe_reset`` only."""

    def __init__(self, env):
        self.env = env
        self.td = env.reset()
        self.run(1)

    def run(self, n: int) -> float:
        env, td = self.env, self.td
        total = 0.0
        for _ in range(n):
            td.set("action", _policy(td.get("observation")))
            t0 = time.perf_counter()
            _, td = env.step_and_maybe_reset(td)
            total += time.perf_counter() - t0
        self.td = td
        return total


class _SimStepper:
    """The bare simulation at the bench speed, balanced by lean_steer (reset when it fails)."""

    def __init__(self):
        from ..bicycle import BicycleSimulation, minimal_state

        self.sim = BicycleSimulation()
        self.q0 = minimal_state(speed=BENCH_SPEED, roll=0.01, roll_rate=0.05)
        self.sim.reset(self.q0)

    def run(self, n: int) -> float:
        sim = self.sim
        total = 0.0
        q = sim.q
        for _ in range(n):
            a = lean_steer(float(q[3]), float(q[7]), 0.0)
            t0 = time.perf_counter()
            res = sim.step(a)
            total += time.perf_counter() - t0
            q = res.q
            if not res.ok or abs(q[3]) > 0.7:
                sim.reset(self.q0)
                q = sim.q
        return total


def _best_rate(stepper: "_Stepper", n_steps: int, chunks: int, steps_per_call: int = 1) -> float:
    """Steps per second of the fastest of ``chunks`` chunks of n_steps / chunks calls."""
    per = max(1, n_steps // chunks)
    return steps_per_call * per / min(stepper.run(per) for _ in range(chunks))


def measure_env(n_steps: int = 1000, settings: str = "prop", seed: int = 0, keys=None, chunks: int = 10) -> float:
    """Steps per second of the transformed env in this process (fastest chunk)."""
    from .factory import make_env

    env = make_env(settings, seed=seed, speed=BENCH_SPEED, keys=keys)
    try:
        return _best_rate(_Stepper(env), n_steps, chunks)
    finally:
        env.close()


def measure_env_and_sim(n_steps: int = 1000, chunks: int = 10, settings: str = "prop", seed: int = 0,
                        keys=None) -> tuple[float, float, float]:
    """(env steps/s, share of the env's time spent in the simulation, bare simulation steps/s).

    Env and bare simulation run in alternating chunks of n_steps / chunks steps; each rate is taken
    from its fastest chunk (as the bicycle section does: the machine may be shared)."""
    from .factory import make_env

    env = make_env(settings, seed=seed, speed=BENCH_SPEED, keys=keys)
    sim = env.base_env.sim
    inner = sim.step
    spent = [0.0]

    def timed_step(steer_set):
        t0 = time.perf_counter()
        try:
            return inner(steer_set)
        finally:
            spent[0] += time.perf_counter() - t0

    sim.step = timed_step
    try:
        e, s = _Stepper(env), _SimStepper()
        per = max(1, n_steps // chunks)
        best_env = best_sim = float("inf")
        share = 0.0
        for _ in range(chunks):
            best_sim = min(best_sim, s.run(per))
            spent[0] = 0.0
            t_env = e.run(per)
            if t_env < best_env:
                best_env, share = t_env, spent[0] / t_env
    finally:
        del sim.step
        env.close()
    return per / best_env, share, per / best_sim


def measure_parallel(n_steps: int = 1000, num_workers: int = 2, settings: str = "prop", seed: int = 0,
                     polite: bool = True, keys=None, chunks: int = 10, worker_spin_s: float | None = None,
                     fast_copies: bool = True, pin_workers=False) -> float:
    """Total steps per second of a ParallelEnv(num_workers) of transformed envs (n_steps per worker,
    fastest chunk); ``polite=False``: TorchRL's stock ParallelEnv; ``worker_spin_s``,
    ``fast_copies`` and ``pin_workers``: the ``PoliteParallelEnv`` arguments (None: the default spin)."""
    from torchrl.envs import ParallelEnv

    from .factory import make_env
    from .parallel import WORKER_SPIN_S, PoliteParallelEnv

    factory = functools.partial(make_env, settings, speed=BENCH_SPEED, keys=keys)
    if not polite:
        penv = ParallelEnv(num_workers, factory, mp_start_method="fork")
    else:
        spin = WORKER_SPIN_S if worker_spin_s is None else worker_spin_s
        penv = PoliteParallelEnv(num_workers, factory, mp_start_method="fork", worker_spin_s=spin,
                                 fast_copies=fast_copies, pin_workers=pin_workers)
    try:
        penv.set_seed(seed)
        return _best_rate(_Stepper(penv), n_steps, chunks, steps_per_call=num_workers)
    finally:
        penv.close()


def _independent_worker(conn, settings: str, seed: int, per: int, chunks: int, keys) -> None:
    """One process of ``measure_independent``: build and warm up an env, then step it ``chunks``
    times ``per`` steps, each chunk started on the parent's word; send the chunks' seconds back."""
    torch.set_num_threads(1)
    from .factory import make_env

    env = make_env(settings, seed=seed, speed=BENCH_SPEED, keys=keys)
    try:
        stepper = _Stepper(env)
        stepper.run(max(1, per // 2))
        conn.send("ready")
        times = []
        for _ in range(chunks):
            conn.recv()                     # "go": every process starts the chunk together
            times.append(stepper.run(per))
            conn.send("done")
        conn.send(times)
    finally:
        env.close()
        conn.close()


def measure_independent(n_steps: int = 1000, num_processes: int = 2, settings: str = "prop", seed: int = 0,
                        keys=None, chunks: int = 10) -> float:
    """Total steps per second of ``num_processes`` processes that each step their own transformed env
    at the same time, with nothing between them (no pipes per step, no parent work, no lock-step):
    the most any ParallelEnv of that many workers could reach on this machine. Per chunk, the
    processes start together and the chunk's rate is all their steps over the slowest one's time;
    the fastest chunk counts (as everywhere in this section)."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    per = max(1, n_steps // chunks)
    pipes, procs = [], []
    try:
        for i in range(num_processes):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_independent_worker, args=(child, settings, seed + i, per, chunks, keys),
                               daemon=True)
            proc.start()
            child.close()
            pipes.append(parent)
            procs.append(proc)
        for conn in pipes:
            if conn.recv() != "ready":
                raise RuntimeError("a benchmark process did not start")
        for _ in range(chunks):
            for conn in pipes:
                conn.send("go")
            for conn in pipes:
                conn.recv()
        times = [conn.recv() for conn in pipes]
    finally:
        for proc in procs:
            proc.join(timeout=30)
            if proc.is_alive():
                proc.kill()
    return independent_rate(times, per)


def independent_rate(times, per: int) -> float:
    """Steps per second of processes that ran ``per`` steps per chunk at once: ``times[p][c]`` is
    process p's seconds for chunk c. A chunk's rate is all processes' steps over its slowest
    process's time; the fastest chunk counts."""
    if not times or not times[0] or any(len(t) != len(times[0]) for t in times):
        raise ValueError("times must be one equally long list of chunk seconds per process")
    slowest = [max(t[c] for t in times) for c in range(len(times[0]))]
    return len(times) * per / min(slowest)


def run(quick: bool = False, context: Optional[dict] = None) -> dict:
    """The envs section: env_steps_per_s, parallel_env_steps_per_s and their ratios."""
    from .factory import TRAINING_KEYS

    torch.set_num_threads(1)
    n = 150 if quick else 1500
    single, share, sim = measure_env_and_sim(n, chunks=3 if quick else 15)
    parallel = measure_parallel(n, chunks=3 if quick else 15)
    out = {"env_steps_per_s": single, "env_sim_share": share, "env_sim_steps_per_s": sim,
           "env_vs_sim_ratio": single / sim,
           "parallel_env_steps_per_s": parallel, "parallel_speedup": parallel / single}
    control = (context or {}).get("control_steps_per_s")
    if control:
        out["env_overhead_ratio"] = single / float(control)
    if not quick:
        out["env_training_keys_steps_per_s"] = measure_env(n, keys=TRAINING_KEYS, chunks=15)
        out["parallel_env_training_keys_steps_per_s"] = measure_parallel(n, keys=TRAINING_KEYS, chunks=15)
        out["parallel_env_steps_per_s_blocking_workers"] = measure_parallel(n, chunks=15, worker_spin_s=0.0)
        out["parallel_env_steps_per_s_spinning"] = measure_parallel(n, polite=False, chunks=15)
        out["parallel_env_steps_per_s_torchrl_copies"] = measure_parallel(n, chunks=15, fast_copies=False)
        out["parallel_env_steps_per_s_pinned"] = measure_parallel(n, chunks=15, pin_workers=True)
    independent = measure_independent(n, chunks=3 if quick else 15)
    out["independent_env_steps_per_s"] = independent
    out["independent_speedup"] = independent / single
    return out
