"""Paired measurement of ``parallel_speedup``: one env and a 2-worker ``make_parallel_env``, both
alive, stepped in alternating chunks, so that both rates of a round see the same state of a machine
whose speed drifts from one second to the next (``whipple-rl bench`` measures the two one after the
other). Each chunk is ``STEPS`` steps of the bench's lean controller (its time not counted); a
round's ratio is parallel / single of its two chunks. Prints every round and the median.

    OMP_NUM_THREADS=1 python benchmarks/paired_speedup.py [rounds] [--fast-copies=0]

Results: docs/environment.md ("Fast copies").
"""
from __future__ import annotations

import statistics
import sys

import torch

from whipple_rl.envs import bench
from whipple_rl.envs.factory import make_env
from whipple_rl.envs.parallel import make_parallel_env

STEPS = 200


def main(rounds: int = 20, fast_copies: bool = True) -> list[float]:
    torch.set_num_threads(1)
    single = bench._Stepper(make_env("prop", seed=0, speed=bench.BENCH_SPEED))
    penv = make_parallel_env(2, "prop", seed=0, speed=bench.BENCH_SPEED, fast_copies=fast_copies)
    try:
        pair = bench._Stepper(penv)
        single.run(STEPS)
        pair.run(STEPS)
        ratios = []
        for r in range(rounds):
            if r % 2 == 0:
                t_single, t_pair = single.run(STEPS), pair.run(STEPS)
            else:
                t_pair, t_single = pair.run(STEPS), single.run(STEPS)
            rate_single, rate_pair = STEPS / t_single, 2 * STEPS / t_pair
            ratios.append(rate_pair / rate_single)
            print(f"round {r:2d}: one env {rate_single:6.0f}  two workers {rate_pair:6.0f} steps/s  "
                  f"ratio {ratios[-1]:.3f}", flush=True)
        print(f"median ratio {statistics.median(ratios):.3f} over {rounds} rounds "
              f"(min {min(ratios):.3f}, max {max(ratios):.3f})")
        return ratios
    finally:
        penv.close()
        single.env.close()


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 20, fast_copies="--fast-copies=0" not in sys.argv[1:])
