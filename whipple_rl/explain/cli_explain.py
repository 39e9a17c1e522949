"""``whipple-rl explain``: SHAP values of a policy on the benchmark slalom (paper fig. 12).

    whipple-rl explain --policy P --out DIR [--json]
"""
from __future__ import annotations

import json
import sys


def add_arguments(parser) -> None:
    from whipple_rl.evaluation._cli import add_policy_argument

    add_policy_argument(parser)
    parser.add_argument("--speed", default="4", help="speed of the benchmark ride in m/s (default: 4)")
    parser.add_argument("--out", default="whipple-rl-explain", help="output folder (default: ./whipple-rl-explain)")
    parser.add_argument("--max-evals", type=int, default=None,
                        help="model evaluations per observation for the permutation explainer "
                             "(default: 10 permutations, 20 n_obs + 10)")
    parser.add_argument("--n-background", type=int, default=100,
                        help="background observations of the masker (default: 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print shap_ranking.json to stdout")


def run(args) -> int:
    from pathlib import Path

    from whipple_rl.evaluation.metrics import check_speed
    from whipple_rl.explain.shap_explain import explain_policy

    try:
        speed = check_speed(args.speed)
        explain_policy(args.policy, speed=speed, out=args.out, max_evals=args.max_evals,
                       n_background=args.n_background, seed=args.seed, settings=args.settings)
    except (ValueError, FileNotFoundError, NotImplementedError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    record = json.loads((Path(args.out) / "shap_ranking.json").read_text())
    if args.json:
        json.dump(record, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"SHAP ranking on the benchmark slalom at {speed:g} m/s ({record['n_observations']} observations):")
        for i, r in enumerate(record["ranking"], 1):
            print(f"  {i:2d}. {r['feature']:<14} mean |SHAP| {r['mean_abs_shap']:.4f} rad")
    print(f"wrote {args.out}/shap_beeswarm.png and shap_ranking.json", file=sys.stderr)
    return 0
