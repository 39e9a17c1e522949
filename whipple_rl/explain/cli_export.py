"""``whipple-rl export``: a trained run (or checkpoint) -> one self-contained policy file.

    whipple-rl export RUN_DIR_OR_CHECKPOINT --out policy.pt
"""
from __future__ import annotations

import sys


def add_arguments(parser) -> None:
    parser.add_argument("source", help="a run folder or a checkpoint file written by 'whipple-rl train'")
    parser.add_argument("--out", default=None, help="policy file to write (default: SOURCE/policy.pt for a run folder)")
    parser.add_argument("--settings", default=None, help="settings name (default: the run's own)")


def export_run(source, out=None, settings=None):
    """Export the deployed actor of ``source`` to ``out``; returns (path, metadata)."""
    from pathlib import Path

    from whipple_rl.explain.export import export_policy, read_policy_metadata
    from whipple_rl.trainers.checkpoint import load_deterministic_actor

    source = Path(source)
    if not source.exists():
        raise FileNotFoundError(f"{str(source)!r} does not exist (expected a run folder or a checkpoint file)")
    module, info = load_deterministic_actor(source)
    info = dict(info or {})
    settings_name = settings or info.get("settings")
    if not settings_name:
        raise ValueError(f"{str(source)!r}: the checkpoint names no settings; pass --settings")
    if out is None:
        out = (source if source.is_dir() else source.parent) / "policy.pt"
    meta = {k: v for k, v in info.items() if isinstance(v, (str, int, float, bool, type(None), list, dict))}
    meta["source"] = str(source)
    path = export_policy(module, settings_name, out, meta)
    return path, read_policy_metadata(path)


def run(args) -> int:
    try:
        path, meta = export_run(args.source, args.out, args.settings)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}: settings {meta['settings']}, {meta['n_obs']} observations, "
          f"training steps {meta.get('training_steps')}")
    return 0
