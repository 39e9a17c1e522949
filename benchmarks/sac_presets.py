"""Cost of the learner's parts on this machine, the numbers behind the ``fast`` preset.

Measures, in one process and one thread each:
- one SAC update (TorchRL ``SACLoss``, twin Q, batch 256, 16 inputs) for several network widths;
- one step of the fully transformed ``prop`` env (``make_env``) at 4 m/s;
and prints, per preset, the core time one learning step costs (env step + utd x update) and the
learning steps/s that two cores could reach at best. Run with::

    python benchmarks/sac_presets.py [--json]
"""
from __future__ import annotations

import argparse
import json
import time

import torch


def update_ms(hidden: tuple[int, ...], batch: int = 256, n_obs: int = 16, reps: int = 60) -> float:
    """Median wall time of one SAC update (ms) with networks ``hidden``."""
    from whipple_rl.trainers.agent import build_sac, sac_update
    from whipple_rl.trainers.bench import random_batches
    from whipple_rl.trainers.presets import PRESETS

    sac = build_sac(n_obs, PRESETS["fast"].with_(hidden=hidden, batch_size=batch))
    td = random_batches(1, batch, n_obs=n_obs)[0]
    times = []
    for i in range(reps + 10):
        t0 = time.perf_counter()
        sac_update(sac, td)
        if i >= 10:
            times.append(time.perf_counter() - t0)
    times.sort()
    return 1e3 * times[len(times) // 2]


def env_step_ms(steps: int = 600) -> float:
    """Wall time of one step of the transformed prop env (ms), random actions, resets included."""
    from whipple_rl.envs import make_env

    env = make_env("prop", seed=0, speed=4.0)
    env.rollout(20)
    t0 = time.perf_counter()
    n = 0
    while n < steps:
        roll = env.rollout(min(200, steps - n), break_when_any_done=True)
        n += roll.numel()
    dt = (time.perf_counter() - t0) / n
    env.close()
    return 1e3 * dt


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from whipple_rl.trainers.presets import PRESETS

    widths = [(256, 256), (128, 128), (64, 64)]
    upd = {f"{h[0]}x{len(h)}": update_ms(h) for h in widths}
    env_ms = env_step_ms()
    presets = {}
    for name, p in PRESETS.items():
        u = upd[f"{p.hidden[0]}x{len(p.hidden)}"] if p.hidden in widths else update_ms(p.hidden)
        core_ms = env_ms + p.utd * u
        presets[name] = {"hidden": list(p.hidden), "utd": p.utd, "update_ms": round(u, 2),
                         "core_ms_per_step": round(core_ms, 3),
                         "best_steps_per_s_2_cores": round(2e3 / core_ms, 1),
                         "hours_for_2M_steps": round(2e6 / (2e3 / core_ms) / 3600, 2)}
    result = {"update_ms": {k: round(v, 2) for k, v in upd.items()}, "env_step_ms": round(env_ms, 3),
              "presets": presets}
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(f"env step (prop, transformed, 1 process): {env_ms:.3f} ms")
        for k, v in upd.items():
            print(f"SAC update, batch 256, {k}: {v:.2f} ms")
        for name, d in presets.items():
            print(f"preset {name}: {d['core_ms_per_step']} core-ms per learning step -> at best "
                  f"{d['best_steps_per_s_2_cores']} steps/s on 2 cores, {d['hours_for_2M_steps']} h for 2M steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
