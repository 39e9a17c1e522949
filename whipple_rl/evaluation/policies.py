"""``load_policy``: one entry point for every kind of policy the commands accept.

A policy (docs/dev/contracts.md) is any object with ``__call__(obs: np.ndarray[..., n_obs]) ->
np.ndarray[...]`` (steering set angle, rad), ``.settings`` (settings name) and ``.feature_names``.

``POLICY_KINDS`` lists every kind of policy spec, in the order ``load_policy`` tries them: the named
kinds (the shipped agents ``pretrained`` and ``pretrained-prop``, the baseline ``lqr``), then a run
folder, then a file (a policy file or a trainer file). Adding a kind means adding one entry there.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from whipple_rl.assets import SHIPPED_AGENTS
from whipple_rl.policy_file import PolicyFormatError, TorchPolicy, live_policy, load_policy_file

#: the file of the default shipped agent (``--policy pretrained``)
PRETRAINED_PATH = SHIPPED_AGENTS["pretrained"]
#: the file of the shipped agent of the paper's ``prop`` setting (``--policy pretrained-prop``)
PRETRAINED_PROP_PATH = SHIPPED_AGENTS["pretrained-prop"]
#: name of the exported policy inside a run folder
RUN_POLICY_NAME = "policy.pt"
#: classical baselines served by whipple_rl.control
BASELINE_NAMES = ("lqr",)


class PretrainedNotAvailableError(FileNotFoundError):
    """No trained agent is shipped in ``whipple_rl/assets/`` (yet)."""


@dataclass(frozen=True)
class PolicyKind:
    """One kind of policy spec.

    ``name``: how the spec is written (``"pretrained"``, ``"lqr"``; ``"RUN_DIR"`` and ``"FILE"`` for
    the path kinds); ``description``: one line for help texts and error messages; ``load(spec,
    settings)`` builds the policy; ``is_path``: for a path kind, does a spec name such a path (None:
    the spec is the name itself, in any case); ``baseline``: a classical controller (evaluate leaves
    it out of T(v)).
    """

    name: str
    description: str
    load: Callable[[str, "str | None"], Any]
    is_path: "Callable[[Path], bool] | None" = None
    baseline: bool = False

    @property
    def path(self) -> bool:
        """Is the spec of this kind a path (a file or folder) rather than a name?"""
        return self.is_path is not None

    def matches(self, text: str) -> bool:
        """Does the spec ``text`` (stripped) name this kind?"""
        if self.is_path is not None:
            return self.is_path(Path(text).expanduser())
        return text.lower() == self.name


def is_policy(obj: Any) -> bool:
    """True if ``obj`` already satisfies the policy contract."""
    return callable(obj) and hasattr(obj, "settings") and hasattr(obj, "feature_names")


def _shipped_path(name: str) -> Path:
    # read at call time: tests point these module names at a missing file
    return {"pretrained": PRETRAINED_PATH, "pretrained-prop": PRETRAINED_PROP_PATH}[name]


def _load_shipped(spec: str, settings: str | None):
    name = spec.lower()
    path = _shipped_path(name)
    if not path.is_file():
        raise PretrainedNotAvailableError(
            f"no trained agent is shipped yet: {name!r} names whipple_rl/assets/{path.name}, which does not "
            f"exist. Train one with 'whipple-rl train', export it with 'whipple-rl export RUN --out "
            f"whipple_rl/assets/{path.name}', or use --policy lqr (the classical baseline)"
        )
    return load_policy_file(path)


def load_baseline(name: str, settings: str | None = None):
    """The classical baseline ``name`` (one of ``BASELINE_NAMES``) for ``settings`` (default
    ``"prop"``), from ``whipple_rl.control`` (imported here, when asked for)."""
    if name not in BASELINE_NAMES:
        raise ValueError(f"unknown baseline {name!r}; valid baselines: {', '.join(BASELINE_NAMES)}")
    from whipple_rl.control import load_lqr

    return load_lqr(settings=settings or "prop")


def _load_baseline_kind(spec: str, settings: str | None):
    return load_baseline(spec.lower(), settings)   # through the module name: tests replace it


def _trainer_policy(path: Path, settings: str | None):
    """The deployed actor of a run folder or trainer file, wrapped as a live policy."""
    from whipple_rl.trainers.checkpoint import load_deterministic_actor

    module, info = load_deterministic_actor(path)
    info = dict(info or {})
    return live_policy(module, info.get("settings") or settings or "prop", metadata=info, source=str(path))


def _load_run_folder(spec: str, settings: str | None):
    path = Path(spec).expanduser()
    exported = path / RUN_POLICY_NAME
    if exported.is_file():
        return load_policy_file(exported)
    try:
        return _trainer_policy(path, settings)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"run folder {str(path)!r} has neither {RUN_POLICY_NAME} nor a checkpoint: {exc}") from exc


def _load_file(spec: str, settings: str | None):
    """A policy file, else a trainer's checkpoint.pt / deployed.pt (its deployed actor); a policy
    file needs no trainer code."""
    path = Path(spec).expanduser()
    try:
        return load_policy_file(path)
    except PolicyFormatError as not_a_policy:
        from whipple_rl.trainers.checkpoint import CheckpointError

        try:
            return _trainer_policy(path, settings)
        except (CheckpointError, KeyError, FileNotFoundError):
            raise not_a_policy from None


#: every kind of policy spec, in the order load_policy tries them
POLICY_KINDS: tuple[PolicyKind, ...] = (
    PolicyKind("pretrained", "the shipped agent (whipple_rl/assets/pretrained.pt: relcurv, the LQR plus a "
               "learned correction)", _load_shipped),
    PolicyKind("pretrained-prop", "the shipped agent of the paper's prop setting "
               "(whipple_rl/assets/pretrained-prop.pt)", _load_shipped),
    PolicyKind("lqr", "the gain-scheduled LQR baseline (whipple_rl.control)", _load_baseline_kind, baseline=True),
    PolicyKind("RUN_DIR", "a run folder of 'whipple-rl train' (its policy.pt, else its checkpoints)",
               _load_run_folder, is_path=Path.is_dir),
    PolicyKind("FILE", "a policy file (from 'whipple-rl export') or a trainer file (checkpoint.pt, "
               "deployed.pt, a validated snapshot)", _load_file, is_path=Path.is_file),
)


def policy_kinds_text() -> str:
    """The valid policy specs in one line, for help texts and error messages."""
    return "; ".join(f"{kind.name if kind.path else repr(kind.name)}: {kind.description}" for kind in POLICY_KINDS)


def policy_kind(spec: str | os.PathLike) -> PolicyKind:
    """The kind of the policy spec ``spec``; ``ValueError`` listing the valid kinds otherwise."""
    text = os.fspath(spec).strip()
    for kind in POLICY_KINDS:
        if kind.matches(text):
            return kind
    raise ValueError(f"unknown policy {text!r}: no such file or folder, nor a policy name; expected "
                     f"{policy_kinds_text()}")


def baseline_name(spec: Any) -> str | None:
    """The baseline a policy spec names (``"lqr"``, ``" LQR "`` -> ``"lqr"``), or None for anything else."""
    if isinstance(spec, (str, os.PathLike)):
        name = os.fspath(spec).strip().lower()
        if name in BASELINE_NAMES:
            return name
    return None


def check_layout(policy, settings: str) -> None:
    """Raise ``ValueError`` if ``policy``'s observation layout differs from ``settings``' layout."""
    from whipple_rl.settings import feature_names, get_settings

    expected = list(feature_names(get_settings(settings)))
    got = list(policy.feature_names)
    if got != expected:
        raise ValueError(
            f"policy {getattr(policy, 'source', '') or policy!r} expects observations "
            f"[{', '.join(got)}] (settings {policy.settings!r}) but settings {settings!r} give "
            f"[{', '.join(expected)}]"
        )


def load_policy(x: Any, settings: str | None = None):
    """Load a policy from any spec of ``POLICY_KINDS`` (``"pretrained"``, ``"pretrained-prop"``,
    ``"lqr"``, a run folder, a policy file, a trainer checkpoint.pt / deployed.pt), or pass a policy
    object through.

    ``settings``: if given, the policy's observation layout must match these settings (a
    ``ValueError`` names both layouts otherwise); baselines are built for these settings.
    Errors: ``ValueError`` for unknown names (listing the valid kinds), ``PolicyFormatError`` (a
    ``ValueError``) for a file of another format, ``PretrainedNotAvailableError`` (a
    ``FileNotFoundError``) when no agent is shipped, ``FileNotFoundError`` for a run folder without
    policy.
    """
    if is_policy(x):
        policy = x
    elif isinstance(x, (str, os.PathLike)):
        text = os.fspath(x).strip()
        policy = policy_kind(text).load(text, settings)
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
    "BASELINE_NAMES", "POLICY_KINDS", "PRETRAINED_PATH", "PRETRAINED_PROP_PATH", "PolicyFormatError", "PolicyKind",
    "PretrainedNotAvailableError", "TorchPolicy", "baseline_name", "check_layout", "is_policy", "live_policy",
    "load_baseline", "load_policy", "policy_kind", "policy_kinds_text", "split_policy_list",
]
