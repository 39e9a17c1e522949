"""``whipple-rl export``: a trained run (or checkpoint) -> one self-contained policy file.

    whipple-rl export RUN_DIR_OR_CHECKPOINT --out policy.pt
    whipple-rl export pretrained --residual-speed-power 2 --symmetrize --out scheduled.pt
"""
from __future__ import annotations

import math
import sys


def add_arguments(parser) -> None:
    parser.add_argument("source", help="a run folder or a checkpoint file written by 'whipple-rl train', or a "
                                       "policy file exported from one (a file, 'pretrained', 'pretrained-prop')")
    parser.add_argument("--out", default=None, help="policy file to write (default: SOURCE/policy.pt for a run folder)")
    parser.add_argument("--settings", default=None, help="settings name (default: the run's own)")
    parser.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE",
                        help="extra metadata to record in the file (repeatable), e.g. --meta note=...")
    parser.add_argument("--symmetrize", action="store_true",
                        help="export the mirror-symmetrised actor (a(obs) - a(mirror(obs))) / 2 "
                             "(whipple_rl.evaluation.symmetry)")
    parser.add_argument("--residual-speed-power", type=float, default=None, metavar="P",
                        help="a residual agent only: schedule its correction on the speed, min(1, v / 7 m/s)^P "
                             "times itself (whipple_rl.trainers.residual; 0: unscheduled; default: as trained)")


def parse_meta(items) -> dict:
    """``["k=v", ...]`` -> ``{"k": "v"}`` (ValueError for an item without '='); a value that reads
    as a number (``4736``, ``0.5``) is stored as one, anything else as the string."""
    meta = {}
    for item in items or []:
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--meta expects KEY=VALUE, got {item!r}")
        meta[key.strip()] = _number_or_text(value)
    return meta


def _number_or_text(value: str):
    for kind in (int, float):
        try:
            number = kind(value)
        except ValueError:
            continue
        if kind is int or math.isfinite(number):
            return number
    return value


def _run_summary(source) -> dict:
    """What the run folder's summary.json says about how the agent was made (empty if none)."""
    import json

    folder = source if source.is_dir() else source.parent
    if folder.name == "validated" and not (folder / "summary.json").exists():
        folder = folder.parent   # a snapshot in RUN/validated/ (train --keep-validated)
    path = folder / "summary.json"
    try:
        s = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    keep = {"command": "command", "wall_seconds": "training_wall_seconds", "steps": "run_total_steps",
            "steps_to_curriculum_end": "steps_to_curriculum_end", "curriculum_complete": "run_curriculum_complete",
            "preset": "preset", "seed": "seed"}
    return {new: s[old] for old, new in keep.items() if s.get(old) is not None}


#: metadata of a policy file that a new export writes anew (not carried over from a policy-file source)
_WRITTEN_ANEW = ("format", "format_version", "feature_names", "n_obs", "mirror_symmetrized", "library_version",
                 "torch_version", "machine", "action_low", "action_high", "action_unit", "source")


def export_run(source, out=None, settings=None, extra_meta=None, symmetrize=False, speed_power=None):
    """Export the deployed actor of ``source`` to ``out``; returns (path, metadata).

    source: a run folder, a trainer file (``deployed.pt``, ``checkpoint.pt``, a validated snapshot), or
    a policy file exported from a trainer actor (a path, ``"pretrained"``, ``"pretrained-prop"``:
    its network is exported anew; a symmetrised file without ``symmetrize`` warns that the
    symmetrisation is not kept). symmetrize: write the mirror-symmetrised actor instead
    (``trainers.agent.SymmetrizedActor``); the metadata then says ``mirror_symmetrized: true``.
    speed_power: for a residual agent, the exponent of its correction's speed schedule
    (``trainers.residual.speed_scale``; None: as trained); the metadata records it as
    ``residual_speed_power`` (and the trained one as ``trained_residual_speed_power`` when it differs).

    The metadata holds the deployed record (settings, seed, steps of the deployed actor, validation
    error), what the run's summary.json says (command, training wall seconds and steps, steps to
    curriculum end) and ``extra_meta``.
    """
    from pathlib import Path

    from whipple_rl.assets import SHIPPED_AGENTS
    from whipple_rl.policy_file import read_policy_metadata
    from whipple_rl.trainers.checkpoint import CheckpointError, export_deployed, load_actor_record, policy_file_record

    name = str(source).strip().lower()
    source = SHIPPED_AGENTS[name] if name in SHIPPED_AGENTS else Path(source)
    if not source.exists():
        raise FileNotFoundError(f"{str(source)!r} does not exist (expected a run folder, a checkpoint or a policy file)")
    earlier = {}   # a policy file's own metadata (command, selection, ...): the network stays the same
    try:
        record, _ = load_actor_record(source)
    except CheckpointError:
        try:
            record = policy_file_record(source)
        except CheckpointError as exc:
            raise ValueError(f"{str(source)!r} is neither a trainer file nor a policy file exported from a trainer "
                             f"actor ({exc})") from None
        if out is None:
            raise ValueError(f"{str(source)!r} is a policy file: pass --out for the file to write")
        source_meta = read_policy_metadata(source)
        earlier = {k: v for k, v in source_meta.items() if k not in _WRITTEN_ANEW}
        if source_meta.get("mirror_symmetrized") and not symmetrize:
            import warnings

            warnings.warn(f"{str(source)!r} is mirror-symmetrised; the file written holds its network as trained, "
                          f"not symmetrised (pass symmetrize=True, --symmetrize, to keep the symmetrisation)",
                          stacklevel=2)
    info = {**earlier, **{k: v for k, v in record.items() if k not in ("net_state", "format", "version")}}
    settings_name = settings or info.get("settings")
    if not settings_name:
        raise ValueError(f"{str(source)!r}: the checkpoint names no settings; pass --settings")
    if out is None:
        out = (source if source.is_dir() else source.parent) / "policy.pt"
    meta = {k: v for k, v in info.items() if isinstance(v, (str, int, float, bool, type(None), list, dict))}
    meta.update(_run_summary(source))
    meta.update(extra_meta or {})
    meta["source"] = name if name in SHIPPED_AGENTS else str(source)
    try:   # export_deployed checks the schedule (a residual agent, a power in range) before writing
        path = export_deployed(record, settings_name, out, meta, symmetrize=symmetrize, speed_power=speed_power)
    except ValueError as exc:
        raise ValueError(f"{str(source)!r}: {exc}") from None
    return path, read_policy_metadata(path)


def run(args) -> int:
    try:
        path, meta = export_run(args.source, args.out, args.settings, parse_meta(args.meta),
                                symmetrize=args.symmetrize, speed_power=args.residual_speed_power)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}: settings {meta['settings']}, {meta['n_obs']} observations, "
          f"training steps {meta.get('training_steps')}")
    return 0
