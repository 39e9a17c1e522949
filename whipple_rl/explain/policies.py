"""``load_policy``: one entry point for every kind of policy the commands accept.

A policy (docs/dev/contracts.md) is any object with ``__call__(obs: np.ndarray[..., n_obs]) ->
np.ndarray[...]`` (steering set angle, rad), ``.settings`` (settings name) and ``.feature_names``.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from whipple_rl.explain.export import PolicyFormatError, TorchPolicy, load_policy_file

#: where the shipped agent lives
ASSETS_DIR = Path(__file__).resolve().parent.parent / "assets"
PRETRAINED_PATH = ASSETS_DIR / "pretrained.pt"
#: name of the exported policy inside a run folder
RUN_POLICY_NAME = "policy.pt"
#: classical baselines served by whipple_rl.control
BASELINE_NAMES = ("lqr",)


class PretrainedNotAvailableError(FileNotFoundError):
    """No trained agent is shipped in ``whipple_rl/assets/`` (yet)."""


def is_policy(obj: Any) -> bool:
    """True if ``obj`` already satisfies the policy contract."""
    return callable(obj) and hasattr(obj, "settings") and hasattr(obj, "feature_names")


def baseline_name(spec: Any) -> str | None:
    """The baseline a policy spec names (``"lqr"``, ``" LQR "`` -> ``"lqr"``), or None for anything else."""
    if isinstance(spec, (str, os.PathLike)):
        name = os.fspath(spec).strip().lower()
        if name in BASELINE_NAMES:
            return name
    return None


def _valid_names_text() -> str:
    return ("a policy file (from 'whipple-rl export'), a run folder (containing policy.pt or "
            "checkpoints), 'pretrained' or a baseline name (" + ", ".join(repr(n) for n in BASELINE_NAMES) + ")")


def load_baseline(name: str, settings: str | None = None):
    """A classical baseline from ``whipple_rl.control`` (imported lazily) as a policy."""
    try:
        import whipple_rl.control as control
    except ImportError as exc:  # pragma: no cover - the package exists in the skeleton
        raise ImportError(f"baseline {name!r} needs whipple_rl.control, which cannot be imported: {exc}") from exc
    kwargs = {} if settings is None else {"settings": settings}
    for factory_name in ("load_baseline", "make_baseline", "make_policy", "baseline_policy"):
        factory = getattr(control, factory_name, None)
        if callable(factory):
            return factory(name, **kwargs)
    for class_name in ("LQRPolicy", "LqrPolicy", "LQRController"):
        cls = getattr(control, class_name, None)
        if cls is not None and name == "lqr":
            return cls(**kwargs)
    raise NotImplementedError(
        f"baseline {name!r} is not available: whipple_rl.control provides no baseline factory yet"
    )


def _load_run_folder(path: Path, settings: str | None):
    exported = path / RUN_POLICY_NAME
    if exported.is_file():
        return load_policy_file(exported)
    # no exported policy: fall back to the trainer's checkpoint reader (needs the trainer code)
    try:
        import whipple_rl.trainers.checkpoint  # noqa: F401  (reading checkpoints needs the trainer code)
    except ImportError as exc:
        raise FileNotFoundError(
            f"run folder {str(path)!r} has no {RUN_POLICY_NAME}; export one with "
            f"'whipple-rl export {path} --out {exported}' (reading checkpoints needs "
            f"whipple_rl.trainers.checkpoint, which cannot be imported: {exc})"
        ) from exc
    try:
        return _trainer_policy(path, settings)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"run folder {str(path)!r} has neither {RUN_POLICY_NAME} nor a checkpoint: {exc}") from exc


def _trainer_policy(path: Path, settings: str | None):
    """The deployed actor of a run folder or trainer file, wrapped as a live policy."""
    from whipple_rl.trainers.checkpoint import load_deterministic_actor

    module, info = load_deterministic_actor(path)
    info = dict(info or {})
    return live_policy(module, info.get("settings") or settings or "prop", metadata=info, source=str(path))


def _load_trainer_file(path: Path, settings: str | None, not_a_policy: Exception):
    """A trainer's checkpoint.pt / deployed.pt as a live policy (its deployed actor); re-raises
    ``not_a_policy`` for any other file."""
    try:
        from whipple_rl.trainers.checkpoint import CheckpointError
    except ImportError:
        raise not_a_policy from None
    try:
        return _trainer_policy(path, settings)
    except (CheckpointError, KeyError, FileNotFoundError):
        raise not_a_policy from None


def live_policy(module, settings_name: str, metadata: dict | None = None, source: str = "") -> TorchPolicy:
    """Wrap a live torch actor (float32 obs [..., n_obs] -> [..., 1]) as a policy."""
    from whipple_rl.explain.export import _batch_actor, _settings_feature_names

    names = list((metadata or {}).get("feature_names") or _settings_feature_names(settings_name))
    wrapped = _batch_actor(module).eval()
    return TorchPolicy(module=wrapped, settings=settings_name, feature_names=names,
                       metadata=dict(metadata or {}), source=source)


def check_layout(policy, settings: str) -> None:
    """Raise ``ValueError`` if ``policy``'s observation layout differs from ``settings``' layout."""
    from whipple_rl.explain.export import _settings_feature_names

    expected = _settings_feature_names(settings)
    got = list(policy.feature_names)
    if got != expected:
        raise ValueError(
            f"policy {getattr(policy, 'source', '') or policy!r} expects observations "
            f"[{', '.join(got)}] (settings {policy.settings!r}) but settings {settings!r} give "
            f"[{', '.join(expected)}]"
        )


def load_policy(x: Any, settings: str | None = None):
    """Load a policy from a policy file, a trainer checkpoint.pt / deployed.pt, a run folder,
    ``"pretrained"``, ``"lqr"``, or pass a policy through.

    ``settings``: if given, the policy's observation layout must match these settings (a
    ``ValueError`` names both layouts otherwise); baselines are built for these settings.
    Errors: ``ValueError`` for unknown names, ``PolicyFormatError`` (a ``ValueError``) for a file of
    another format, ``PretrainedNotAvailableError`` (a ``FileNotFoundError``) when no agent is
    shipped, ``FileNotFoundError`` for a run folder without policy.
    """
    if is_policy(x):
        policy = x
    elif isinstance(x, (str, os.PathLike)):
        text = os.fspath(x).strip()
        if text == "pretrained":
            if not PRETRAINED_PATH.is_file():
                raise PretrainedNotAvailableError(
                    "no trained agent is shipped yet: whipple_rl/assets/pretrained.pt does not exist. "
                    "Train one with 'whipple-rl train', export it with 'whipple-rl export RUN --out "
                    "whipple_rl/assets/pretrained.pt', or use --policy lqr (the classical baseline)"
                )
            policy = load_policy_file(PRETRAINED_PATH)
        elif baseline_name(text) is not None:
            policy = load_baseline(baseline_name(text), settings)
        else:
            path = Path(text).expanduser()
            if path.is_dir():
                policy = _load_run_folder(path, settings)
            elif path.is_file():
                try:
                    policy = load_policy_file(path)
                except PolicyFormatError as exc:
                    policy = _load_trainer_file(path, settings, exc)
            else:
                raise ValueError(f"unknown policy {text!r}: no such file or folder; expected {_valid_names_text()}")
    else:
        raise TypeError(f"policy must be a str, a path or a policy object, got {type(x).__name__}")
    if settings is not None:
        check_layout(policy, settings)
    return policy


def split_policy_list(text: str) -> list[str]:
    """``"a.pt,lqr"`` -> ``["a.pt", "lqr"]``; ``ValueError`` on an empty list or empty entry."""
    items = [item.strip() for item in str(text).split(",")]
    if not items or any(not item for item in items):
        raise ValueError(f"malformed --policy list {text!r}: expected P or P1,P2,... without empty entries")
    return items


__all__ = [
    "BASELINE_NAMES", "PRETRAINED_PATH", "PolicyFormatError", "PretrainedNotAvailableError",
    "baseline_name", "check_layout", "is_policy", "live_policy", "load_baseline", "load_policy", "split_policy_list",
]
