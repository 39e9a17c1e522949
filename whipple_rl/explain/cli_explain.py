"""``whipple-rl explain``: SHAP values of a policy on the benchmark slalom (paper fig. 12), on a ride
along your own path, or on a file of recorded observations.

    whipple-rl explain --policy P --out DIR [--json]                       # the benchmark slalom
    whipple-rl explain --policy P --path FILE --speed 4 --out DIR          # a ride along FILE (.json/.csv path)
    whipple-rl explain --policy P --observations FILE --out DIR            # .npy/.npz/.csv, one row per step
"""
from __future__ import annotations

import json
import sys

import numpy as np


def add_arguments(parser) -> None:
    from whipple_rl.evaluation._cli import add_policy_argument

    add_policy_argument(parser)
    parser.add_argument("--speed", default="4", help="speed of the ride in m/s (default: 4)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--path", default=None, metavar="FILE",
                        help="explain a ride along your own path (a .json file of elements or a .csv of "
                             "waypoints x, y in m) at --speed, every observation of the ride")
    source.add_argument("--observations", default=None, metavar="FILE",
                        help="explain recorded observations: .npy (n, n_obs), .npz with an 'observation' array "
                             "(e.g. ride.npz of 'whipple-rl ride') or .csv (one row per step; a header row must "
                             "name the policy's features)")
    parser.add_argument("--max-observations", type=int, default=400,
                        help="explain at most this many observations of --path or --observations, evenly "
                             "spaced (default: 400)")
    parser.add_argument("--out", default="whipple-rl-explain", help="output folder (default: ./whipple-rl-explain)")
    parser.add_argument("--max-evals", type=int, default=None,
                        help="model evaluations per observation for the permutation explainer "
                             "(default: 10 permutations, 20 n_obs + 10)")
    parser.add_argument("--n-background", type=int, default=100,
                        help="background observations of the masker (default: 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print shap_ranking.json to stdout")


def load_observations(file, feature_names) -> np.ndarray:
    """Observations (n, n_obs) from a .npy, .npz ('observation') or .csv file; ``ValueError`` naming the
    file (and the row) when it does not parse or does not fit ``feature_names``."""
    from pathlib import Path

    file = Path(file)
    names = list(feature_names)
    if not file.is_file():
        raise FileNotFoundError(f"observation file {str(file)!r} does not exist")
    suffix = file.suffix.lower()
    try:
        if suffix == ".npy":
            X = np.load(file, allow_pickle=False)
        elif suffix == ".npz":
            with np.load(file, allow_pickle=False) as data:
                if "observation" not in data:
                    raise ValueError(f"{file}: no 'observation' array; arrays: {', '.join(data.files)}")
                X = data["observation"]
        elif suffix == ".csv":
            lines = [ln for ln in file.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
            if lines and any(c.isalpha() for c in lines[0].replace("e-", "").replace("e+", "")):
                header = [h.strip() for h in lines[0].split(",")]
                if header != names:
                    raise ValueError(f"{file}: header names [{', '.join(header)}] but the policy observes "
                                     f"[{', '.join(names)}]")
                lines = lines[1:]
            rows = []
            for i, ln in enumerate(lines):
                try:
                    rows.append([float(c) for c in ln.split(",")])
                except ValueError:
                    raise ValueError(f"{file}: data row {i}: not a list of numbers: {ln.strip()!r}") from None
                if len(rows[-1]) != len(names):
                    raise ValueError(f"{file}: data row {i}: {len(rows[-1])} values, the policy observes {len(names)} "
                                     f"({', '.join(names)})")
            X = np.array(rows, dtype=float).reshape(-1, len(names))
        else:
            raise ValueError(f"{file}: unknown observation file type {file.suffix!r}; expected .npy, .npz or .csv")
    except (OSError, EOFError) as exc:
        raise ValueError(f"{file}: cannot read observations: {exc}") from None
    X = np.asarray(X)
    if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] != len(names):
        raise ValueError(f"{file}: expected observations of shape (n >= 1, {len(names)}) ({', '.join(names)}), "
                         f"got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError(f"{file}: observations must be finite (row {int(np.flatnonzero(~np.isfinite(X).all(1))[0])})")
    return X.astype(np.float32)


def _evenly(X: np.ndarray, n: int) -> np.ndarray:
    if n < 1:
        raise ValueError(f"--max-observations must be >= 1, got {n}")
    if len(X) <= n:
        return X
    return X[np.unique(np.linspace(0, len(X) - 1, n).round().astype(int))]


def explain_observations(policy, X, out, source: str, max_evals=None, n_background=100, seed=0,
                         extra: dict | None = None) -> dict:
    """SHAP of ``policy`` on observations ``X``; writes shap_beeswarm.png and shap_ranking.json in ``out``."""
    from pathlib import Path

    from whipple_rl.explain.shap_explain import save_beeswarm, shap_explanation, shap_ranking

    explanation = shap_explanation(policy, X, feature_names=policy.feature_names, n_background=n_background,
                                   max_evals=max_evals, seed=seed)
    ranking = shap_ranking(explanation)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    save_beeswarm(explanation, out / "shap_beeswarm.png", title=f"SHAP on {source}")
    record = dict({"ranking": ranking, "settings": policy.settings,
                   "policy": str(getattr(policy, "source", "") or policy), "n_observations": int(len(X)),
                   "source": source, "unit": "rad"}, **(extra or {}))
    (out / "shap_ranking.json").write_text(json.dumps(record, indent=1))
    return record


def run(args) -> int:
    from pathlib import Path

    from whipple_rl.evaluation.metrics import check_speed
    from whipple_rl.explain.shap_explain import explain_policy

    try:
        speed = check_speed(args.speed)
        if args.path is None and args.observations is None:
            explain_policy(args.policy, speed=speed, out=args.out, max_evals=args.max_evals,
                           n_background=args.n_background, seed=args.seed, settings=args.settings)
            source = f"the benchmark slalom at {speed:g} m/s"
        else:
            from whipple_rl.evaluation.policies import load_policy

            policy = load_policy(args.policy, settings=args.settings)
            if args.observations is not None:
                X = load_observations(args.observations, policy.feature_names)
                source = f"{Path(args.observations).name} ({len(X)} recorded observations)"
                extra = {"observations_file": str(args.observations)}
            else:
                from whipple_rl.evaluation.rides import ride
                from whipple_rl.paths.files import load_path_file

                path = load_path_file(args.path)   # checked before the ride
                result = ride(policy, path, speed, settings=args.settings, path_name=Path(args.path).name)
                X = result.observation
                source = f"a ride along {Path(args.path).name} at {speed:g} m/s"
                extra = {"path_file": str(args.path), "speed": float(speed), "ride_failed": result.failed,
                         "ride_failure_reason": result.failure_reason}
            n_all = len(X)
            X = _evenly(X, args.max_observations)
            extra["observations_available"] = int(n_all)
            explain_observations(policy, X, args.out, source, max_evals=args.max_evals,
                                 n_background=args.n_background, seed=args.seed, extra=extra)
    except (ValueError, FileNotFoundError, NotImplementedError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    record = json.loads((Path(args.out) / "shap_ranking.json").read_text())
    if args.json:
        json.dump(record, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"SHAP ranking on {source} ({record['n_observations']} observations):")
        for i, r in enumerate(record["ranking"], 1):
            print(f"  {i:2d}. {r['feature']:<14} mean |SHAP| {r['mean_abs_shap']:.4f} rad")
    print(f"wrote {args.out}/shap_beeswarm.png and shap_ranking.json", file=sys.stderr)
    return 0
