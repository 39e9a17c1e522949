"""Self-contained policy files: export a deterministic actor, load it back as a policy.

The file format every layer shares: the trainer writes ``policy.pt`` at the end of a run,
``whipple-rl export`` writes any actor, the evaluation and explain commands read it back (through
``whipple_rl.explain.load_policy``). It imports nothing of the library but ``whipple_rl.settings``.

A policy file is one ``torch.export`` archive (``torch.export.save``) of the deterministic actor
(float32 observation ``[B, n_obs]`` -> steering set angle ``[B, 1]`` in rad) with a JSON metadata
record stored inside the archive (``extra/whipple_rl_policy.json``): settings name, observation
layout (feature names), action bounds (rad), library version, training steps and whatever the
caller adds (command, seed, wall time, ...). Loading needs torch and numpy only: no trainer code,
no Python class of the original network.
"""
from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

#: name of the metadata record inside the archive
METADATA_NAME = "whipple_rl_policy.json"
#: value of metadata["format"]
FORMAT_NAME = "whipple-rl-policy"
FORMAT_VERSION = 1
#: steering set angle limit (rad) = radians(70), the paper's action interval
DEFAULT_ACTION_BOUND = float(np.radians(70.0))


def _json_default(obj):
    """numpy scalars/arrays, paths and tuples-like values in metadata -> JSON values."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (os.PathLike,)):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"metadata value of type {type(obj).__name__} is not JSON-serialisable: {obj!r}")


class PolicyFormatError(ValueError):
    """A file is not a whipple-rl policy file (or a damaged one)."""


def _settings_feature_names(settings_name: str) -> list[str]:
    """Feature names of the observation for the named settings (from ``whipple_rl.settings``)."""
    from whipple_rl.settings import feature_names, get_settings

    return list(feature_names(get_settings(settings_name)))


def export_policy(
    module: Any,
    settings_name: str,
    path: str | os.PathLike,
    metadata: Mapping[str, Any] | None = None,
    *,
    feature_names: list[str] | None = None,
    action_bounds: tuple[float, float] | None = None,
) -> Path:
    """Write ``module`` (float32 obs ``[..., n_obs]`` -> steering set angle ``[..., 1]`` rad) to one file.

    ``settings_name`` names the settings whose observation layout the module expects; the feature
    names come from ``whipple_rl.settings.feature_names`` unless ``feature_names`` is given.
    ``metadata`` is stored as well (JSON-serialisable values: e.g. ``training_steps``, ``seed``,
    ``command``, ``wall_time_s``). Returns the path written.
    """
    import torch

    import whipple_rl

    if not isinstance(settings_name, str) or not settings_name:
        raise ValueError(f"settings_name must be a non-empty str, got {settings_name!r}")
    if feature_names is None:
        feature_names = _settings_feature_names(settings_name)
    feature_names = [str(f) for f in feature_names]
    n_obs = len(feature_names)
    low, high = action_bounds if action_bounds is not None else (-DEFAULT_ACTION_BOUND, DEFAULT_ACTION_BOUND)
    if not low < high:
        raise ValueError(f"action_bounds must satisfy low < high, got {action_bounds!r}")

    meta: dict[str, Any] = dict(metadata or {})
    meta.update(
        format=FORMAT_NAME,
        format_version=FORMAT_VERSION,
        settings=settings_name,
        feature_names=feature_names,
        n_obs=n_obs,
        action_low=float(low),
        action_high=float(high),
        action_unit="rad",
        library_version=whipple_rl.__version__,
        torch_version=torch.__version__,
    )
    if meta.get("training_steps") is None:   # the trainer's metadata calls it "steps"
        meta["training_steps"] = meta.get("steps")
    try:
        meta_json = json.dumps(meta, indent=1, sort_keys=True, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"metadata must be JSON-serialisable: {exc}") from exc

    wrapper = _batch_actor(module).eval()
    example = torch.zeros(2, n_obs, dtype=torch.float32)
    with torch.no_grad():
        try:
            out = module(example)
        except Exception as exc:
            raise ValueError(f"module cannot be called on float32 observations [2, {n_obs}] "
                             f"(settings {settings_name!r}): {exc}") from exc
    if tuple(out.shape) not in ((2, 1), (2,)):
        raise ValueError(
            f"module must map float32 observations [B, {n_obs}] to actions [B, 1]; got output shape "
            f"{tuple(out.shape)} for input [2, {n_obs}]"
        )
    batch = torch.export.Dim("batch", min=1)
    with torch.no_grad():
        program = torch.export.export(wrapper, (example,), dynamic_shapes=({0: batch},))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()   # through a buffer: torch.export insists on the .pt2 suffix for file names
    torch.export.save(program, buffer, extra_files={METADATA_NAME: meta_json})
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_bytes(buffer.getvalue())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


_BATCH_ACTOR_CLASS = None


def _batch_actor(actor):
    """Wrap ``actor`` as a module [B, n_obs] float32 -> [B, 1] (class made lazily: torch imported late)."""
    global _BATCH_ACTOR_CLASS
    if _BATCH_ACTOR_CLASS is None:
        import torch

        class BatchActor(torch.nn.Module):
            """The actor with its output reshaped to one action per row."""

            def __init__(self, actor):
                super().__init__()
                self.actor = actor

            def forward(self, obs):
                return self.actor(obs).reshape(obs.shape[0], 1)

        _BATCH_ACTOR_CLASS = BatchActor
    return _BATCH_ACTOR_CLASS(actor)


def read_policy_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """The metadata record of a policy file, without loading the network.

    Raises ``FileNotFoundError`` if there is no such file and ``PolicyFormatError`` if the file is
    not a whipple-rl policy file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"policy file {str(path)!r} does not exist")
    expected = (
        f"a whipple-rl policy file (a torch.export archive written by whipple_rl.policy_file.export_policy "
        f"or 'whipple-rl export', containing extra/{METADATA_NAME})"
    )
    if not zipfile.is_zipfile(path):
        raise PolicyFormatError(f"{str(path)!r} is not {expected}: it is not a zip archive")
    with zipfile.ZipFile(path) as archive:
        names = [n for n in archive.namelist() if n.endswith("/extra/" + METADATA_NAME)]
        if not names:
            raise PolicyFormatError(f"{str(path)!r} is not {expected}: no policy metadata inside")
        try:
            meta = json.loads(archive.read(names[0]).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise PolicyFormatError(f"{str(path)!r}: damaged policy metadata ({exc})") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        raise PolicyFormatError(f"{str(path)!r} is not {expected}: metadata format is not {FORMAT_NAME!r}")
    if int(meta.get("format_version", -1)) > FORMAT_VERSION:
        raise PolicyFormatError(
            f"{str(path)!r} has policy format version {meta.get('format_version')}; this library reads "
            f"versions up to {FORMAT_VERSION}: upgrade whipple-rl"
        )
    for key in ("settings", "feature_names", "n_obs"):
        if key not in meta:
            raise PolicyFormatError(f"{str(path)!r}: policy metadata lacks {key!r}")
    return meta


@dataclass
class TorchPolicy:
    """A policy backed by a torch module: numpy obs ``[..., n_obs]`` -> steering set angle ``[...]`` rad.

    ``module`` maps float32 ``[B, n_obs]`` to ``[B, 1]`` (an exported program's module or a live
    actor). ``settings`` is the settings name, ``feature_names`` the observation layout.
    """

    module: Any
    settings: str
    feature_names: list[str]
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    @property
    def n_obs(self) -> int:
        return len(self.feature_names)

    @property
    def action_bounds(self) -> tuple[float, float]:
        low = self.metadata.get("action_low", -DEFAULT_ACTION_BOUND)
        high = self.metadata.get("action_high", DEFAULT_ACTION_BOUND)
        return float(low), float(high)

    def __call__(self, obs) -> np.ndarray:
        import torch

        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim == 0 or obs.shape[-1] != self.n_obs:
            raise ValueError(
                f"observation must have shape [..., {self.n_obs}] (settings {self.settings!r}: "
                f"{', '.join(self.feature_names)}), got shape {obs.shape}"
            )
        lead = obs.shape[:-1]
        flat = torch.from_numpy(np.ascontiguousarray(obs.reshape(-1, self.n_obs)))
        with torch.no_grad():
            out = self.module(flat)
        out = out.detach().cpu().numpy().astype(np.float64).reshape(lead)
        return out

    def __repr__(self) -> str:
        return f"TorchPolicy(settings={self.settings!r}, n_obs={self.n_obs}, source={self.source!r})"

    # a loaded exported program does not pickle: re-load it from its file in another process; a live
    # actor (e.g. from a trainer's deployed.pt) travels as its inner module and is wrapped again
    def __getstate__(self):
        state = dict(self.__dict__)
        if self.metadata.get("format") == FORMAT_NAME and self.source and Path(self.source).is_file():
            state["module"] = None
        elif _BATCH_ACTOR_CLASS is not None and isinstance(self.module, _BATCH_ACTOR_CLASS):
            state["module"], state["_live_actor"] = None, self.module.actor
        return state

    def __setstate__(self, state):
        live = state.pop("_live_actor", None)
        self.__dict__.update(state)
        if live is not None:
            self.module = _batch_actor(live).eval()
        elif self.module is None:
            self.module = _load_program(Path(self.source))


def live_policy(module, settings_name: str, metadata: dict | None = None, source: str = "") -> TorchPolicy:
    """Wrap a live torch actor (float32 obs ``[..., n_obs]`` -> steering set angle ``[..., 1]`` rad) as a
    policy; the observation layout is ``metadata["feature_names"]`` or that of ``settings_name``."""
    names = list((metadata or {}).get("feature_names") or _settings_feature_names(settings_name))
    wrapped = _batch_actor(module).eval()
    return TorchPolicy(module=wrapped, settings=settings_name, feature_names=names,
                       metadata=dict(metadata or {}), source=source)


def _load_exported(path: Path):
    """The ``torch.export`` program of a policy file (PolicyFormatError when it does not load)."""
    import torch

    try:
        with open(path, "rb") as fh:
            return torch.export.load(io.BytesIO(fh.read()))
    except Exception as exc:  # torch raises various types for foreign archives
        raise PolicyFormatError(f"{str(path)!r}: cannot load the exported actor ({type(exc).__name__}: {exc})") from exc


def _load_program(path: Path):
    return _load_exported(path).module()


def load_policy_file(path: str | os.PathLike) -> TorchPolicy:
    """Load a policy file written by :func:`export_policy`."""
    path = Path(path)
    meta = read_policy_metadata(path)
    module = _load_program(path)
    names = [str(f) for f in meta["feature_names"]]
    if len(names) != int(meta["n_obs"]):
        raise PolicyFormatError(f"{str(path)!r}: metadata has {len(names)} feature names but n_obs={meta['n_obs']}")
    return TorchPolicy(module=module, settings=str(meta["settings"]), feature_names=names, metadata=meta,
                       source=str(path.resolve()))


def exported_actor_net_state(path: str | os.PathLike) -> tuple[dict, dict[str, Any]]:
    """The trainer-side actor network inside a policy file: its state dict and the file's metadata.

    Policy files written from a trainer actor (``whipple-rl export``, with or without
    ``--symmetrize``) hold the whole TanhNormal actor network (``ObservationScale`` and the MLP with
    its two outputs, loc and raw scale) under some ``...net.`` prefix; this returns that state under
    the network's own keys ("0.scale", "1.0.weight", ...), e.g. to start a training run from a
    shipped agent (``whipple-rl train --init-actor``). Raises ``PolicyFormatError`` when the file
    holds no such network (an exported baseline, a foreign module).
    """
    path = Path(path)
    meta = read_policy_metadata(path)  # format checks first
    program = _load_exported(path)
    state: dict = {}
    for key, value in program.state_dict.items():
        head, sep, tail = key.rpartition("net.")
        if sep and (head == "" or head.endswith(".")) and tail[:1].isdigit():
            if tail in state:
                raise PolicyFormatError(f"{str(path)!r}: more than one actor network inside (key {key!r})")
            state[tail] = value.detach().clone()
    if not any(k.endswith(".weight") for k in state):
        raise PolicyFormatError(f"{str(path)!r}: no trainer actor network inside (parameters: "
                                f"{', '.join(sorted(program.state_dict)) or 'none'})")
    return state, meta
