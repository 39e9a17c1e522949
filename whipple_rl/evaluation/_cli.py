"""Shared bits of the evaluation and explain commands."""
from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

POLICY_HELP = ("policy: a policy file (whipple-rl export), a run folder, 'pretrained' (the shipped agent), "
               "'pretrained-prop' (the shipped agent of the paper's prop setting) or 'lqr' (the classical "
               "baseline); whipple_rl.explain.POLICY_KINDS lists them")


def add_policy_argument(parser, multiple: bool = False, default: str = "pretrained") -> None:
    parser.add_argument("--policy", default=default,
                        help=POLICY_HELP + (" ; several as a comma list P1,P2,..." if multiple else "")
                        + f" (default: {default})")
    parser.add_argument("--settings", default=None,
                        help="env settings to ride with (default: each policy's own; the observation "
                             "layouts must match)")


def eprint(*args, **kwargs) -> None:
    """Print to stderr (stdout is kept for --json)."""
    print(*args, file=sys.stderr, **kwargs)


def safe_name(label: str, width: int = 60) -> str:
    """A file-name-safe version of a policy label."""
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(label)).strip("._") or "policy"
    return name[-width:]


def policy_label(spec: str) -> str:
    """Short label of a policy spec: the name, or the file/folder name."""
    p = Path(spec)
    if spec in ("pretrained", "pretrained-prop", "lqr"):
        return spec
    if p.name == "policy.pt" and p.parent.name:
        return p.parent.name
    return p.stem if p.suffix else (p.name or spec)


def unique_labels(specs: list[str]) -> list[str]:
    labels = [policy_label(s) for s in specs]
    if len(set(labels)) != len(labels):
        labels = list(specs)
    if len(set(labels)) != len(labels):
        labels = [f"{lab}#{i}" for i, lab in enumerate(labels)]
    return labels


def to_jsonable(obj: Any) -> Any:
    """Numpy scalars/arrays -> python; non-finite floats -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(obj: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_jsonable(obj), indent=1))
    return path


def fail(message: str, code: int = 2) -> int:
    eprint(f"error: {message}")
    return code
