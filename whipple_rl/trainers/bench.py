"""``whipple-rl bench``, learner section: the SAC update and a short training run.

Keys (one run measures them all, so their ratios are comparable):

- ``sac_update_ms_eager``: one plain eager TorchRL update (``SACLoss``, three Adam optimisers, soft
  target update) with the ``fast`` preset's networks and batch, median over many updates (ms).
- ``sac_update_ms``: the same update as ``whipple-rl train --compile`` runs it (``CompiledSACLoss``,
  fused Adam, ``PolyakUpdate``), on the same batches (ms); ``sac_update_speedup`` = eager / fast.
- ``sac_compile_s``: the fast path's first update, i.e. its compilation (s).
- ``sac_update_ms_eager_layer_norm``, ``sac_update_ms_layer_norm``: the same two with LayerNorm
  critics, the networks of the default ``residual`` recipe (``trainers.recipes``), in the same run.
- ``train_env_steps_per_s``, ``train_updates_per_s``: a short ``prop`` run of the ``fast`` preset
  (``whipple-rl train`` defaults), from its summary.

``quick`` (for tests): fewer updates, no compilation (``sac_update_compiled`` is False and
``sac_update_ms`` times the uncompiled wrapper with the fast parts) and a training run of a few hundred
steps on the stand-in env, collected in-process.
"""
from __future__ import annotations

import statistics
import tempfile
import time
from typing import Optional

import torch
from tensordict import TensorDict

from .agent import build_sac, sac_update
from .compiled_loss import CompiledSACLoss
from .presets import PRESETS

#: observation length of the benchmarked networks (the paper's q' and t_P)
N_OBS = 16


def random_batches(n: int, batch_size: int, n_obs: int = N_OBS, seed: int = 0) -> list[TensorDict]:
    """``n`` replay-buffer-like samples for timing or checking SAC updates: standard-normal
    observations, steering set angles uniform in [-1.2, 1.2] rad, rewards in [0, 1), about 1 % done
    (terminated) transitions; reproducible for a ``seed``."""
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(n):
        done = torch.rand(batch_size, 1, generator=g) < 0.01
        out.append(TensorDict({"observation": torch.randn(batch_size, n_obs, generator=g),
                               "action": torch.rand(batch_size, 1, generator=g) * 2.4 - 1.2,
                               "next": {"observation": torch.randn(batch_size, n_obs, generator=g),
                                        "reward": torch.rand(batch_size, 1, generator=g),
                                        "done": done, "terminated": done.clone()}}, [batch_size]))
    return out


def _median_ms(update, batches, n: int) -> float:
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        update(batches[i % len(batches)])
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def measure_sac_update(n_updates: int = 200, compile: bool = True, preset_name: str = "fast",
                       critic_layer_norm: bool | None = None) -> dict:
    """Eager and fast SAC update times (ms) with the preset's networks and batch, one thread
    (``critic_layer_norm``: LayerNorm critics or not, None: the preset's)."""
    preset = PRESETS[preset_name]
    if critic_layer_norm is not None:
        preset = preset.with_(critic_layer_norm=bool(critic_layer_norm))
    threads = torch.get_num_threads()
    torch.set_num_threads(preset.torch_threads)
    try:
        batches = random_batches(16, preset.batch_size)
        torch.manual_seed(0)
        eager = build_sac(N_OBS, preset, obs_scale=[1.0] * N_OBS)
        torch.manual_seed(0)
        fast = build_sac(N_OBS, preset, obs_scale=[1.0] * N_OBS, fast=True)
        loss_fn = CompiledSACLoss(fast.loss, compile=compile)
        t0 = time.perf_counter()
        sac_update(fast, batches[0], loss_fn=loss_fn)
        compile_s = time.perf_counter() - t0

        def run_eager(b):
            sac_update(eager, b)

        def run_fast(b):
            sac_update(fast, b, loss_fn=loss_fn)

        warm = max(3, n_updates // 10)
        _median_ms(run_eager, batches, warm)
        _median_ms(run_fast, batches, warm)
        # interleaved halves, so that a slow moment of the machine hits both
        e1 = _median_ms(run_eager, batches, n_updates // 2)
        f1 = _median_ms(run_fast, batches, n_updates // 2)
        e2 = _median_ms(run_eager, batches, n_updates // 2)
        f2 = _median_ms(run_fast, batches, n_updates // 2)
    finally:
        torch.set_num_threads(threads)
    eager_ms, fast_ms = (e1 + e2) / 2, (f1 + f2) / 2
    return {"sac_update_ms_eager": round(eager_ms, 3), "sac_update_ms": round(fast_ms, 3),
            "sac_update_speedup": round(eager_ms / fast_ms, 3), "sac_compile_s": round(compile_s, 2),
            "sac_update_compiled": bool(compile)}


def measure_training(total_steps: int = 6000, standin: bool = False) -> dict:
    """env steps/s and updates/s of a short run with ``whipple-rl train``'s defaults (``fast``)."""
    from .trainer import TrainConfig, train

    extra = {}
    if standin:
        from .standin import StandinRanges, make_standin_env

        extra = dict(env_factory=make_standin_env, for_part=StandinRanges.for_part, lerp=StandinRanges.lerp)
    preset = PRESETS["fast"].with_(init_random_frames=min(2000, total_steps // 3))
    if standin:  # in-process collection: no worker start-up in a test
        preset = preset.with_(workers=1, collector="parallel", frames_per_batch=100)
    with tempfile.TemporaryDirectory() as out:
        cfg = TrainConfig(settings="prop", seed=0, total_steps=total_steps, out_dir=out, preset=preset,
                          progress=False, status_every_s=None, export=False, checkpoint_every=10 * total_steps,
                          **extra)
        summary = train(cfg).summary
    return {"train_env_steps_per_s": summary["env_steps_per_s"], "train_updates_per_s": summary["updates_per_s"]}


def run(quick: bool = False, context: Optional[dict] = None) -> dict:
    """The learner section of ``whipple-rl bench`` (see the module docstring)."""
    out = measure_sac_update(n_updates=20 if quick else 200, compile=not quick, critic_layer_norm=False)
    norm = measure_sac_update(n_updates=20 if quick else 200, compile=not quick, critic_layer_norm=True)
    out.update({"sac_update_ms_eager_layer_norm": norm["sac_update_ms_eager"],
                "sac_update_ms_layer_norm": norm["sac_update_ms"]})
    out.update(measure_training(total_steps=600 if quick else 6000, standin=quick))
    return out
