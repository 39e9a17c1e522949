"""Probe: can two envs in lock-step beat 1.6 x one env on this machine if only two processes run?

A ParallelEnv of 2 workers runs three processes (parent + 2 workers) on the 2 cores. Here the parent
steps env 0 itself while one forked worker steps env 1, with the data movement a shared-memory
ParallelEnv does (the worker writes its output into shared tensordicts, the parent clones them and
stacks both envs' outputs into a batch of 2). Prints the rate of one env alone, of the pair, their
ratio, and where the pair's time per batched step goes (microseconds): env 0's step in the parent,
the wait for the worker after it, and the gather (clone + stack).

    OMP_NUM_THREADS=1 python benchmarks/inline_worker_probe.py [steps] [--pin]

``--pin`` pins the parent to CPU 0 and the worker to CPU 1. Results: docs/environment.md
("A worker in the parent").
"""
from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import sys
import time

import torch

from whipple_rl.envs import bench
from whipple_rl.envs.factory import make_env
from whipple_rl.envs.parallel import WORKER_SPIN_S, _spinning_poll

CHUNKS = 10


def _worker(conn, root_shared, next_shared, flag, pin: bool) -> None:
    torch.set_num_threads(1)
    mpc.Connection.poll = _spinning_poll(WORKER_SPIN_S)   # spin before blocking, as make_parallel_env
    if pin:
        os.sched_setaffinity(0, {1})
    env = make_env("prop", seed=1, speed=bench.BENCH_SPEED)
    root_shared.update_(env.reset())
    conn.send("ready")
    while True:
        conn.poll(None)
        if conn.recv() == "stop":
            break
        out, root = env.step_and_maybe_reset(root_shared.clone(False))  # action written by the parent
        next_shared.update_(out.get("next"))
        root_shared.update_(root)
        flag[0] = 1


def main(n_steps: int = 1500, pin: bool = False) -> dict:
    torch.set_num_threads(1)
    if pin:
        os.sched_setaffinity(0, {0})
    single = bench.measure_env(n_steps, chunks=CHUNKS)
    env0 = make_env("prop", seed=0, speed=bench.BENCH_SPEED)
    td0 = env0.reset()
    out0, _ = env0.step_and_maybe_reset(td0.set("action", torch.zeros(1)))
    root_shared = td0.clone().share_memory_()
    next_shared = out0.get("next").clone().share_memory_()
    flag = mp.RawArray("b", 1)
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_worker, args=(child, root_shared, next_shared, flag, pin), daemon=True)
    proc.start()
    if parent.recv() != "ready":
        raise RuntimeError("the worker did not start")
    td0 = env0.reset()
    root1 = root_shared.select(*td0.keys()).clone()
    per = max(1, n_steps // CHUNKS)
    spent = [0.0, 0.0, 0.0]   # env 0 step (+ send), wait for the worker, gather
    best = float("inf")
    try:
        for _ in range(CHUNKS):
            chunk = 0.0
            for _ in range(per):
                act0 = bench._policy(td0.get("observation"))
                act1 = bench._policy(root1.get("observation"))
                t0 = time.perf_counter()
                root_shared.set_("action", act1)
                parent.send("step")
                out0, root0 = env0.step_and_maybe_reset(td0.set("action", act0))
                t1 = time.perf_counter()
                while not flag[0]:
                    os.sched_yield()
                flag[0] = 0
                t2 = time.perf_counter()
                root1 = root_shared.select(*root0.keys()).clone()
                torch.stack([out0.get("next"), next_shared.clone()])
                torch.stack([root0, root1])
                t3 = time.perf_counter()
                spent[0] += t1 - t0
                spent[1] += t2 - t1
                spent[2] += t3 - t2
                chunk += t3 - t0
                td0 = root0
            best = min(best, chunk)
    finally:
        parent.send("stop")
        proc.join(5)
        env0.close()
    pair = 2 * per / best
    n = per * CHUNKS
    return {"env_steps_per_s": single, "pair_steps_per_s": pair, "speedup": pair / single,
            "env0_step_us": 1e6 * spent[0] / n, "wait_us": 1e6 * spent[1] / n, "gather_us": 1e6 * spent[2] / n}


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    r = main(int(args[0]) if args else 1500, pin="--pin" in sys.argv)
    print(f"one env {r['env_steps_per_s']:.0f} steps/s, pair {r['pair_steps_per_s']:.0f} steps/s, "
          f"speedup {r['speedup']:.3f}; per batched step: env 0 {r['env0_step_us']:.0f} us, "
          f"wait {r['wait_us']:.0f} us, gather {r['gather_us']:.0f} us")
