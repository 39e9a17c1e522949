"""Atomic checkpoints of a training run, and loading the deployed deterministic actor.

Files of a run DIR: ``checkpoint.pt`` (resumable state), ``deployed.pt`` (the deployed actor),
``summary.json``, ``logs/``, optionally ``buffer/`` (TorchRL memmap storage of the replay buffer) and
``policy.pt`` (written by ``whipple_rl.policy_file.export_policy``).
All files are written to a temporary name first and moved into place (``os.replace``), so a crash
never leaves a half-written checkpoint; an unreadable or mismatched checkpoint is never overwritten.
"""
from __future__ import annotations

import os
import random
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch

CHECKPOINT_NAME = "checkpoint.pt"
DEPLOYED_NAME = "deployed.pt"
CHECKPOINT_FORMAT = "whipple-rl-checkpoint"
DEPLOYED_FORMAT = "whipple-rl-deployed-actor"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: unreadable, not ours, or from another run configuration."""


def atomic_torch_save(obj: Any, path: str | os.PathLike) -> None:
    """``torch.save`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            torch.save(obj, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(text: str, path: str | os.PathLike) -> None:
    """Write ``text`` to ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def save_buffer_atomic(replay_buffer, folder: str | os.PathLike) -> None:
    """Dump a TorchRL replay buffer (memmap storage) to ``folder``, replacing it atomically."""
    folder = Path(folder)
    tmp = folder.with_name(f".{folder.name}.tmp")
    old = folder.with_name(f".{folder.name}.old")
    for p in (tmp, old):
        if p.exists():
            shutil.rmtree(p)
    replay_buffer.dumps(tmp)
    if folder.exists():
        os.replace(folder, old)
    os.replace(tmp, folder)
    if old.exists():
        shutil.rmtree(old)


def rng_state() -> dict:
    """RNG states of torch, numpy (global) and python's random, in a weights_only-loadable form."""
    name, keys, pos, has_gauss, cached = np.random.get_state()
    return {"torch": torch.get_rng_state(),
            "numpy": {"name": name, "keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos),
                      "has_gauss": int(has_gauss), "cached": float(cached)},
            "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    n = state["numpy"]
    np.random.set_state((n["name"], n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"], n["cached"]))
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))


def _load(path: Path, expected_format: str) -> dict:
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unreadable, truncated, not a torch file
        raise CheckpointError(f"{str(path)!r} is not a readable {expected_format} file "
                              f"({type(exc).__name__}: {exc}); it was left untouched") from exc
    if not isinstance(data, dict) or data.get("format") != expected_format:
        raise CheckpointError(f"{str(path)!r} is not a {expected_format} file; it was left untouched")
    if data.get("version") != VERSION:
        raise CheckpointError(f"{str(path)!r} has version {data.get('version')!r}, expected {VERSION}")
    return data


def _with_preset_defaults(saved: dict) -> dict:
    """A checkpoint's preset dict with the fields added since it was written at their defaults (so
    that a run saved before ``n_step`` existed resumes under the same preset); as saved if it does
    not make a ``Preset``."""
    from .presets import Preset

    try:
        return Preset.from_dict(saved).to_dict()
    except (TypeError, ValueError, KeyError):
        return dict(saved)


def load_checkpoint(path: str | os.PathLike, settings: str | None = None,
                    preset: dict | None = None) -> dict:
    """Load a training checkpoint; with ``settings``/``preset`` given, check that they match.

    Raises CheckpointError (clear message, file untouched) when unreadable or mismatched.
    """
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise CheckpointError(f"no checkpoint at {str(path)!r}")
    data = _load(path, CHECKPOINT_FORMAT)
    if settings is not None and data["settings"] != settings:
        raise CheckpointError(f"{str(path)!r} was trained with settings {data['settings']!r}, "
                              f"not {settings!r}; use the same --settings or another --out")
    saved = _with_preset_defaults(data["preset"])
    if preset is not None and saved != preset:
        diff = sorted(k for k in set(preset) | set(saved) if preset.get(k) != saved.get(k))
        raise CheckpointError(f"{str(path)!r} was trained with preset {data['preset'].get('name')!r} "
                              f"which differs from {preset.get('name')!r} in {', '.join(diff)}; "
                              f"use the same --preset or another --out")
    return data


def deployed_record(net_state: dict, *, n_obs: int, hidden: tuple[int, ...], limit: float, settings: str,
                    preset: str, steps: int, seed: int, deployed_kind: str, curriculum_complete: bool,
                    validation_error: float | None, residual_prior: str | None = None,
                    residual_speed_power: float = 0.0) -> dict:
    """The content of ``deployed.pt``. ``residual_prior``: "lqr" for a residual agent (the network is
    the correction to the LQR's steering, ``limit`` its bound: ``trainers.residual``), else None;
    ``residual_speed_power``: the exponent of its correction's speed schedule (0: none)."""
    return {"format": DEPLOYED_FORMAT, "version": VERSION, "net_state": net_state, "n_obs": int(n_obs),
            "hidden": [int(h) for h in hidden], "limit": float(limit), "settings": settings,
            "preset": preset, "steps": int(steps), "seed": int(seed), "deployed_kind": deployed_kind,
            "curriculum_complete": bool(curriculum_complete),
            "validation_error": None if validation_error is None else float(validation_error),
            "residual_prior": residual_prior, "residual_speed_power": float(residual_speed_power)}


def deployed_module(record: dict) -> torch.nn.Module:
    """The deterministic actor of a deployed record: obs [..., n_obs] -> steering set angle [..., 1]
    (rad); for a residual agent the LQR baseline plus the network's correction."""
    from .agent import deterministic_actor

    module = deterministic_actor(record["n_obs"], tuple(record["hidden"]), record["net_state"], record["limit"])
    prior = record.get("residual_prior")
    if prior is None:
        return module
    from .residual import RESIDUAL_PRIOR, residual_actor

    if prior != RESIDUAL_PRIOR:
        raise CheckpointError(f"unknown residual prior {prior!r} (known: {RESIDUAL_PRIOR!r})")
    return residual_actor(module, record["settings"], float(record.get("residual_speed_power") or 0.0))


def _run_file(path: Path) -> Path:
    """A run folder's actor file (``deployed.pt``, else ``checkpoint.pt``); any other path as is."""
    if path.is_dir():
        return path / DEPLOYED_NAME if (path / DEPLOYED_NAME).exists() else path / CHECKPOINT_NAME
    return path


def _actor_record(data, fmt) -> dict | None:
    """The deployed-actor record of a loaded trainer file of format ``fmt`` (a checkpoint: its
    deployed actor, else its current one); None for any other format."""
    if fmt == DEPLOYED_FORMAT:
        return data
    if fmt == CHECKPOINT_FORMAT:
        return data.get("deployed") or data["current_actor"]
    return None


def load_actor_record(run_dir_or_file: str | os.PathLike) -> tuple[dict, Path]:
    """The deployed record of a run DIR (``deployed.pt``, else the current actor of ``checkpoint.pt``),
    a ``deployed.pt``, validated snapshot or ``checkpoint.pt`` file, and the file it came from.
    ``CheckpointError`` for anything else."""
    path = _run_file(Path(run_dir_or_file))
    if not path.exists():
        raise CheckpointError(f"no deployed actor or checkpoint at {str(run_dir_or_file)!r}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
        fmt = data.get("format") if isinstance(data, dict) else None
    except Exception as exc:
        raise CheckpointError(f"{str(path)!r} is unreadable ({type(exc).__name__}: {exc})") from exc
    rec = _actor_record(data, fmt)
    if rec is None:
        raise CheckpointError(f"{str(path)!r} is neither a deployed actor nor a checkpoint")
    return rec, path


def load_deterministic_actor(run_dir_or_checkpoint: str | os.PathLike) -> tuple[torch.nn.Module, dict]:
    """The deployed deterministic actor of a run and its metadata.

    Accepts a run DIR (uses ``deployed.pt``, else the current actor of ``checkpoint.pt``), a
    ``deployed.pt`` file or a ``checkpoint.pt`` file. The module maps float32 observations
    [..., n_obs] to the steering set angle [..., 1] in rad: limit * tanh(loc), limit = 70 deg (a
    residual agent: the LQR's steering plus the network's correction, ``deployed_module``).
    The dict holds settings, preset, steps, seed, n_obs, deployed_kind, curriculum_complete,
    validation_error, residual_prior, residual_speed_power.
    """
    rec, path = load_actor_record(run_dir_or_checkpoint)
    module = deployed_module(rec)
    meta = {k: v for k, v in rec.items() if k not in ("net_state", "format", "version")}
    meta["source"] = str(path)
    return module, meta


def policy_file_record(source: str | os.PathLike) -> dict:
    """A deployed record (the content of ``deployed.pt``) rebuilt from a policy file exported from a
    trainer actor: a shipped agent's name (``"pretrained"``, ``"pretrained-prop"``) or a file written
    by ``whipple-rl export`` (with or without ``--symmetrize``: the network inside, not the
    symmetrised combination). Its network comes from the file, the rest from the file's metadata.
    ``CheckpointError`` for a file without a trainer network."""
    from whipple_rl.policy_file import read_policy_metadata

    state, info = initial_actor_state(source)
    try:
        meta = read_policy_metadata(info["source"])
    except Exception as exc:
        raise CheckpointError(f"{str(source)!r} is not a policy file ({type(exc).__name__}: {exc})") from exc
    return deployed_record(state, n_obs=int(meta["n_obs"]), hidden=tuple(meta["hidden"]), limit=float(meta["limit"]),
                           settings=str(meta["settings"]), preset=meta.get("preset"), steps=int(meta.get("steps") or 0),
                           seed=int(meta.get("seed") or 0), deployed_kind=str(meta.get("deployed_kind") or "exported"),
                           curriculum_complete=bool(meta.get("curriculum_complete")),
                           validation_error=meta.get("validation_error"), residual_prior=meta.get("residual_prior"),
                           residual_speed_power=float(meta.get("residual_speed_power") or 0.0))


def export_deployed(record: dict, settings: str, path: str | os.PathLike, metadata: dict | None = None,
                    symmetrize: bool = False, speed_power: float | None = None) -> Path:
    """Write the actor of a deployed record (the content of ``deployed.pt``) as a policy file
    (``whipple_rl.policy_file``) to ``path``; its metadata is the record's (without the network)
    updated with ``metadata``. Returns the path written.

    symmetrize: write the mirror-symmetrised actor (``agent.SymmetrizedActor``); the metadata then
    says ``mirror_symmetrized: true``. speed_power: for a residual agent, the exponent of its
    correction's speed schedule (``trainers.residual.speed_scale``; None: as trained); the metadata
    records it as ``residual_speed_power``, and the power the network was trained with as
    ``trained_residual_speed_power`` where the two differ (``ValueError`` for an agent that is not
    residual or a power outside [0, 8])."""
    from whipple_rl.policy_file import export_policy
    from whipple_rl.settings import mirror_signs

    from .agent import SymmetrizedActor
    from .residual import check_speed_power

    meta = {k: v for k, v in record.items() if k not in ("net_state", "format", "version")}
    meta.update(metadata or {})
    if speed_power is not None:
        if not record.get("residual_prior"):
            raise ValueError("a speed schedule at export needs a residual agent (no residual_prior in the record)")
        power = check_speed_power(speed_power)
        # the power the network was trained with: a rescheduled file says so, a trainer record is as trained
        trained = float(meta.pop("trained_residual_speed_power", record.get("residual_speed_power") or 0.0))
        record = {**record, "residual_speed_power": power}
        meta["residual_speed_power"] = power
        if trained != power:
            meta["trained_residual_speed_power"] = trained
    module = deployed_module(record)
    if symmetrize:
        module = SymmetrizedActor(module, mirror_signs(settings))
        meta["mirror_symmetrized"] = True
    return export_policy(module, settings, path, meta)


def initial_actor_state(source: str | os.PathLike) -> tuple[dict, dict]:
    """The actor network state to start a training run from (``whipple-rl train --init-actor``).

    ``source``: a shipped agent's name (``"pretrained"``, ``"pretrained-prop"``: ``whipple_rl.assets``), a run DIR, a ``deployed.pt`` / validated
    snapshot / ``checkpoint.pt`` file (its deployed actor), or a policy file written by ``whipple-rl
    export`` from a trainer actor (a ``--symmetrize``d file gives the network inside it, not the
    symmetrised combination). Returns (state of the TanhNormal actor network: ``ObservationScale``
    "0.scale" and the MLP "1.*", with both outputs), info (source, steps, settings, n_obs where
    known, and ``residual_prior``: "lqr" for a residual agent's correction network). Raises
    ``CheckpointError`` for anything else.
    """
    from whipple_rl.assets import SHIPPED_AGENTS

    text = os.fspath(source).strip()
    if text.lower() in SHIPPED_AGENTS:
        path = SHIPPED_AGENTS[text.lower()]
        if not path.is_file():
            raise CheckpointError(f"no shipped agent at {str(path)!r} to start from")
    else:
        path = Path(text).expanduser()
    path = _run_file(path)
    if not path.is_file():
        raise CheckpointError(f"--init-actor: no such file or run folder: {text!r}")
    import zipfile

    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:
        data = None
    rec = _actor_record(data, data.get("format") if isinstance(data, dict) else None)
    if rec is not None:
        info = {k: rec.get(k) for k in ("settings", "steps", "n_obs", "hidden", "seed", "residual_prior")}
        return dict(rec["net_state"]), {**info, "source": str(path)}
    if zipfile.is_zipfile(path):
        from whipple_rl.policy_file import PolicyFormatError, exported_actor_net_state

        try:
            state, meta = exported_actor_net_state(path)
        except PolicyFormatError as exc:
            raise CheckpointError(f"--init-actor: {exc}") from exc
        info = {k: meta.get(k) for k in ("settings", "steps", "n_obs", "seed", "residual_prior")}
        return state, {**info, "source": str(path)}
    raise CheckpointError(f"--init-actor: {str(path)!r} is neither a trainer file (deployed.pt, "
                          f"checkpoint.pt, validated snapshot) nor a policy file")
