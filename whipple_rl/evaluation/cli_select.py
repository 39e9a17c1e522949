"""``whipple-rl select``: rank candidate agents on the same rides and name the best.

    whipple-rl select RUN/validated [MORE ...] --speeds 2:7:0.5 --out DIR [--json]

Candidates: policy files, run folders, or folders of snapshots (``train --keep-validated`` writes
RUN/validated/step-*.pt). The ranking (failures, then the worst mean distance, then the worst max
distance) goes to DIR/selection.json; export the winner with ``whipple-rl export FILE --out ...``.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from whipple_rl.evaluation._cli import eprint, fail, write_json


def add_arguments(parser) -> None:
    from whipple_rl.evaluation.selection import SELECTION_SEED, SELECTION_SPEEDS

    parser.add_argument("candidates", nargs="+",
                        help="policy files, run folders or folders of snapshots (e.g. RUN/validated)")
    parser.add_argument("--speeds", default=SELECTION_SPEEDS, help=f"speeds in m/s (default: {SELECTION_SPEEDS})")
    parser.add_argument("--paths", default="random", help="path kinds: random, benchmark (default: random)")
    parser.add_argument("--seed", type=int, default=SELECTION_SEED,
                        help=f"seed of the random paths (default: {SELECTION_SEED}; the results page uses 0)")
    parser.add_argument("--n-random", type=int, default=1, help="random paths per speed (default: 1)")
    parser.add_argument("--random-duration", type=float, default=30.0, help="s per random ride (default: 30)")
    parser.add_argument("--top", type=int, default=10, help="rows of the printed ranking (default: 10)")
    parser.add_argument("--out", default="whipple-rl-select", help="output folder (default: ./whipple-rl-select)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: 2)")
    parser.add_argument("--symmetrize", action="store_true",
                        help="rank the candidates' mirror-symmetrised policies (what export --symmetrize ships)")
    parser.add_argument("--json", action="store_true", help="print selection.json to stdout")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from whipple_rl.evaluation.selection import candidate_files, rank_candidates

    try:
        candidates = candidate_files(args.candidates)
        t0 = time.perf_counter()
        scores, rows = rank_candidates(candidates, speeds=args.speeds, paths=args.paths, seed=args.seed,
                                       n_random=args.n_random, random_duration=args.random_duration,
                                       workers=args.workers, progress=not args.no_progress,
                                       symmetrize=args.symmetrize)
    except (ValueError, FileNotFoundError) as exc:
        return fail(f"whipple-rl select: {exc}")
    wall = time.perf_counter() - t0
    out = {"ranking": [s.as_dict() for s in scores], "best": scores[0].policy, "rows": rows,
           "speeds": args.speeds, "paths": args.paths, "seed": args.seed, "n_random": args.n_random,
           "symmetrize": bool(args.symmetrize),
           "wall_time_s": round(wall, 1), "units": {"distance": "m", "speed": "m/s"}}
    path = write_json(out, Path(args.out) / "selection.json")
    if args.json:
        print(json.dumps(out["ranking"], indent=1))
        return 0
    eprint(f"{len(candidates)} candidates x {len(rows) // len(candidates)} rides in {wall:.0f} s -> {path}")
    print(f"{'rank':>4}  {'failures':>8}  {'worst mean (m)':>14}  {'worst max (m)':>13}  policy")
    for i, s in enumerate(scores[:max(1, args.top)], 1):
        print(f"{i:>4}  {s.failures:>8}  {s.worst_mean_distance:>14.3f}  {s.worst_max_distance:>13.3f}  {s.policy}")
    print(f"best: {scores[0].policy}")
    return 0
