"""How long one validation takes in the main process alone and with ``ValidationHelper``.

Rides the shipped agent (``pretrained``, settings ``prop``) ``--rides`` rides of 30 s from resets of
curriculum part ``--part``, without early stop, ``--reps`` times each way, alternating, and prints
the seconds of each validation and the ratio of the medians. Run on an otherwise idle machine::

    python benchmarks/validation_helper.py [--part 4] [--rides 10] [--reps 2] [--json]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import torch


def main() -> None:
    from whipple_rl.envs.ranges import ResetRanges
    from whipple_rl.trainers.agent import deterministic_actor
    from whipple_rl.trainers.checkpoint import initial_actor_state
    from whipple_rl.trainers.collection import default_env_factory
    from whipple_rl.trainers.curriculum import ETA_E, ETA_Y
    from whipple_rl.trainers.validation import ValidationHelper, validation_errors

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", type=int, default=4, choices=(1, 2, 3, 4), help="curriculum part of the resets")
    ap.add_argument("--rides", type=int, default=10, help="rides per validation (>= 2)")
    ap.add_argument("--reps", type=int, default=2, help="validations each way")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    if args.rides < 2 or args.reps < 1:
        ap.error("--rides must be >= 2 and --reps >= 1")
    torch.set_num_threads(1)
    state, info = initial_actor_state("pretrained")
    n_obs, scale = int(info["n_obs"]), state["0.scale"].tolist()
    hidden = (state["1.0.weight"].shape[0], state["1.2.weight"].shape[0])
    actor = deterministic_actor(n_obs, hidden, net_state=state)
    ranges = ResetRanges.for_part(args.part)
    env = default_env_factory(info["settings"], seed=1)
    env.set_reset_ranges(ranges)
    helper = ValidationHelper(default_env_factory, info["settings"], 2, {}, n_obs, hidden, scale)
    ride = dict(ride_steps=600, distance_key="t0", eta_y=ETA_Y, eta_e=ETA_E, early_stop=False)
    try:
        helper.start(actor.net.state_dict(), ranges, 1, 10, "t0", ETA_Y, ETA_E, False)  # wait for its start-up
        helper.result()
        times: dict[str, list[float]] = {"alone": [], "with_helper": []}
        for _ in range(args.reps):
            t0 = time.perf_counter()
            validation_errors(env, actor, args.rides, **ride)
            times["alone"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            helper.validate(env, actor, ranges, args.rides, **ride)
            times["with_helper"].append(time.perf_counter() - t0)
    finally:
        helper.close()
        env.close()
    out = {"part": args.part, "rides": args.rides, "seconds": {k: [round(t, 2) for t in v] for k, v in times.items()},
           "speedup": statistics.median(times["alone"]) / statistics.median(times["with_helper"])}
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out["seconds"].items():
            print(f"{k:12s} " + ", ".join(f"{t:.1f} s" for t in v))
        print(f"speed-up {out['speedup']:.2f}x ({args.rides} rides, part {args.part})")


if __name__ == "__main__":
    main()
