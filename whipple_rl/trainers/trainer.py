"""The SAC training loop with curriculum, validation, checkpoints and logs (``train``).

Read top to bottom: ``TrainConfig`` (everything a run needs), ``Trainer._setup`` (seeds, the
validation env, SAC, curriculum, replay buffer, a resumed state), the state a checkpoint holds
(``save_checkpoint``, ``_restore``), validation (``_do_validation``), one SAC update (``_update``)
and the loop itself (``_run``): collect a batch, store it, make ``utd`` updates per step, follow the
curriculum, validate when due, log, checkpoint; at the end export ``policy.pt``.

Collection lives in ``trainers.collection`` (a TorchRL collector over ``preset.workers`` worker
processes), the validation rides in ``trainers.validation``, the files of a run in
``trainers.checkpoint``. Learning: TorchRL ``SACLoss`` (twin Q, targets, automatic entropy
tuning), ``SoftUpdate``, a ``ReplayBuffer`` (``LazyTensorStorage``, or ``LazyMemmapStorage`` when the
buffer is checkpointed).
"""
from __future__ import annotations

import json
import math
import random
import shutil
import signal
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from tensordict import TensorDict
from torch import nn
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

from ..envs.env import SPEED_SAMPLING
from . import checkpoint as ckpt
from .augment import mirror_transitions
from .agent import build_sac, check_fast_update, deterministic_actor, observation_scale, sac_update
from .compiled_loss import CompiledSACLoss
from .nstep import STEPS_KEY, n_step_transitions
from .collection import REPLAY_KEYS, Collection, run_env_factory, sigint, workers_ignore_stop_signals
from .curriculum import ETA_E, ETA_Y, Curriculum, ValidationSchedule, validation_success
from .presets import PRESETS, Preset
from .randomization import DomainRandomization
from .residual import RESIDUAL_PRIOR, check_penalty, check_residual, check_speed_power, speed_index
from .validation import VALIDATION_SPEEDS, ValidationHelper, better_fallback, ride_ranges, validation_errors

EXIT_OK, EXIT_ERROR, EXIT_NAN = 0, 2, 3
VALIDATED_DIR = "validated"   # snapshots of successful validations after the curriculum end (keep_validated)


@dataclass
class TrainConfig:
    """Everything a run needs. Steps are environment steps summed over workers (learning steps)."""

    settings: str = "prop"
    seed: int = 0
    total_steps: int = 100_000
    out_dir: str = "runs/prop-0"
    preset: Preset = PRESETS["fast"]
    resume: bool = False
    save_buffer: bool = False
    checkpoint_every: int = 25_000
    log_every: int = 2_000
    progress: bool = True
    status_every_s: float | None = 60.0   # progress off: a one-line status on stdout at most this often (s;
                                          # checked at each log point; None: never)
    # curriculum and validation (paper 4.2, 4.3)
    n_dec: int = 10_000
    n_max: int = 1200
    min_gap: int = 4000
    min_gap_complete: int | None = None  # steps between validations once the curriculum is complete
                                         # (None: min_gap); validations then only pick snapshots
    val_rides: int = 10
    val_early_stop: bool = True        # stop a validation at its first ride with e_i > eta_e (same decision)
    val_ride_steps: int = 600          # 30 s at 0.05 s per control step
    val_helper: bool = False           # ride half of each validation in a second process
                                       # (validation.ValidationHelper; about halves a validation on 2 cores)
    val_speeds: str = "random"         # "random": each ride's speed drawn from the ranges (the paper's);
                                       # "spread": evenly spaced over them, ends included (validation.ride_ranges)
    eta_y: float = ETA_Y
    eta_e: float = ETA_E
    distance_key: str = "t0"           # per-step distance t0 (m) under ("next", key), as the env gives it
    # environment
    env_factory: Callable[..., Any] | None = None   # (settings, seed=..., **env_kwargs) -> EnvBase
    env_kwargs: dict = field(default_factory=dict)
    speed_sampling: str = "uniform"    # how the training rides draw their speed (WhippleBicycleEnv's
                                       # speed_sampling: "uniform", the paper's, or "arcsine", more of
                                       # both ends); validation rides stay as val_speeds says
    for_part: Callable[[int], Any] | None = None
    lerp: Callable[[Any, Any, float], Any] | None = None
    export: bool = True
    export_symmetrize: bool = False    # policy.pt holds the mirror-symmetrised deployed actor (agent.SymmetrizedActor)
    export_speed_power: float | None = None  # a residual agent's policy.pt applies its correction scheduled on
                                       # the speed with this power (trainers.residual.speed_scale); None: as trained
    command: str | None = None         # the command line that started the run (summary, exported metadata)
    keep_validated: bool = False       # also write every successful validation after the curriculum end
                                       # to OUT/validated/step-NNNNNNNNN.pt (deployed.pt format, ~50 kB each)
    mirror_augment: bool = False       # store every transition with its mirror image (trainers.augment)
    randomization: DomainRandomization | None = None   # domain randomisation of the training rides
                                       # (trainers.randomization); validation rides stay nominal
    # starting from a trained actor (fine-tuning); ignored on resume
    init_actor: str | None = None      # checkpoint.initial_actor_state source: "pretrained", a run, a file
    start_part: int = 1                # curriculum part of the first resets (4: the full ranges at once)
    critic_warmup: int = 0             # first updates train the critics only (actor and alpha held)
    actor_lr: float | None = None      # the actor's learning rate, if not the preset's lr
    # how the SAC update runs (the same losses and parameter updates either way, tests/test_compiled_loss.py)
    compile_update: bool = False       # SACLoss forward under torch.compile and fused Adam (trainers.compiled_loss);
                                       # the first update compiles (profile_seconds["compile"])
    residual_lqr_deg: float | None = None  # the agent learns a correction of at most this many deg to the
                                       # LQR baseline's steering set angle (trainers.residual); None: the
                                       # agent steers alone (the paper's)
    residual_penalty: float = 0.0      # a residual agent's training reward is lowered by this times
                                       # (correction / bound)^2 per step (trainers.residual); 0: unchanged
    residual_speed_power: float = 0.0  # a residual agent's correction is applied as min(1, v / 7 m/s)^p
                                       # times itself (trainers.residual.speed_scale); 0: not scheduled
    actor_average: float | None = None  # judge and ship an exponential moving average of the actor's weights
                                       # (decay per actor update, e.g. 0.999: about the last 1000 updates)
                                       # instead of the latest actor; collection still uses the latest.
                                       # None: the latest (the paper's). See Trainer.judged_actor


@dataclass
class TrainResult:
    status: str          # "done", "interrupted", "nan_loss"
    exit_code: int
    summary: dict


class _NaNLoss(RuntimeError):
    pass


def _ctrl_c_requests_stop(trainer: "Trainer"):
    """Ctrl-C (SIGINT) or SIGTERM (``kill PID``, a batch scheduler's stop) while training: the first
    sets ``trainer.stop_requested`` (the loop stops at its next batch, writes the checkpoint and exits
    0), a second raises KeyboardInterrupt at once."""

    def handler(signum, frame):
        if trainer.stop_requested:
            raise KeyboardInterrupt
        trainer.stop_requested = True
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"\n{name}: stopping after the current batch and writing a checkpoint "
              "(Ctrl-C again to stop at once)", flush=True)

    return sigint(handler, also=(signal.SIGTERM,))


class Trainer:
    """One training run (see ``train``)."""

    def __init__(self, cfg: TrainConfig, callbacks: list[Callable[["Trainer"], None]] | None = None) -> None:
        self.cfg = cfg
        self.callbacks = list(callbacks or [])
        self.out = Path(cfg.out_dir)
        self.preset = cfg.preset
        self.steps = 0
        self.updates = 0
        self.episodes = 0
        self.wall_before = 0.0
        self.validations: list[dict] = []
        self.deployed: dict | None = None      # last validated after curriculum end
        self.best: dict | None = None          # best validated (fallback)
        self.last_checkpoint_steps: int | None = None
        self.last_losses: dict[str, float] = {}
        self.time_update_s = self.time_validation_s = 0.0
        self.time_first_update_s = 0.0        # this session's first SAC update (the compile, with compile_update)
        self._session_steps = self._session_updates = 0
        self.stop_requested = False            # set by the first Ctrl-C (or by a callback): stop cleanly

    # -- set up ---------------------------------------------------------------------------------
    def _factory(self):
        return run_env_factory(self.cfg)

    def _setup(self) -> None:
        cfg, p = self.cfg, self.preset
        if cfg.randomization is not None and not isinstance(cfg.randomization, DomainRandomization):
            raise ValueError(f"TrainConfig.randomization must be a DomainRandomization or None, "
                             f"got {type(cfg.randomization).__name__}")
        if cfg.start_part not in (1, 2, 3, 4):
            raise ValueError(f"start_part must be 1..4, got {cfg.start_part!r}")
        if cfg.critic_warmup < 0:
            raise ValueError(f"critic_warmup must be >= 0, got {cfg.critic_warmup!r}")
        if cfg.speed_sampling not in SPEED_SAMPLING:
            raise ValueError(f"speed_sampling must be one of {SPEED_SAMPLING}, got {cfg.speed_sampling!r}")
        if cfg.val_speeds not in VALIDATION_SPEEDS:
            raise ValueError(f"val_speeds must be one of {VALIDATION_SPEEDS}, got {cfg.val_speeds!r}")
        if cfg.min_gap_complete is not None and (isinstance(cfg.min_gap_complete, bool)
                                                 or int(cfg.min_gap_complete) != cfg.min_gap_complete
                                                 or cfg.min_gap_complete < 0):
            raise ValueError(f"min_gap_complete must be None or an int >= 0, got {cfg.min_gap_complete!r}")
        if cfg.actor_average is not None and (isinstance(cfg.actor_average, bool)
                                              or not 0.0 < float(cfg.actor_average) < 1.0):
            raise ValueError(f"actor_average must be None or a decay in (0, 1), e.g. 0.999, got {cfg.actor_average!r}")
        if cfg.actor_lr is not None and not float(cfg.actor_lr) > 0:
            raise ValueError(f"actor_lr must be > 0, got {cfg.actor_lr!r}")
        check_fast_update(p, cfg.compile_update)
        ck_path = self.out / ckpt.CHECKPOINT_NAME
        self._resume_data = None
        if cfg.residual_lqr_deg is not None:
            check_residual(cfg.settings, cfg.residual_lqr_deg)
        if check_penalty(cfg.residual_penalty) and cfg.residual_lqr_deg is None:
            raise ValueError("residual_penalty needs a residual agent (residual_lqr_deg, --residual-lqr)")
        if check_speed_power(cfg.residual_speed_power):
            if cfg.residual_lqr_deg is None:
                raise ValueError("residual_speed_power needs a residual agent (residual_lqr_deg, --residual-lqr)")
            speed_index(cfg.settings)   # ValueError naming the layout without a speed
        if cfg.export_speed_power is not None:
            check_speed_power(cfg.export_speed_power)
            if cfg.residual_lqr_deg is None:
                raise ValueError("export_speed_power needs a residual agent (residual_lqr_deg, --residual-lqr)")
            speed_index(cfg.settings)
        if cfg.resume:
            self._resume_data = ckpt.load_checkpoint(ck_path, cfg.settings, p.to_dict())
            for field, flag, default in (("residual_lqr_deg", "--residual-lqr", None),
                                         ("residual_penalty", "--residual-penalty", 0.0),
                                         ("residual_speed_power", "--residual-speed-power", 0.0)):
                saved, asked = self._resume_data.get(field, default), getattr(cfg, field)
                if saved != asked:
                    raise ckpt.CheckpointError(f"{str(ck_path)!r} was trained with {field}={saved!r}, not {asked!r}; "
                                               f"resume with the same {flag} or choose another --out")
        elif ck_path.exists():
            raise ckpt.CheckpointError(f"{str(self.out)!r} already holds a run ({ckpt.CHECKPOINT_NAME}); "
                                       f"pass --resume to continue it or choose another --out")
        self.out.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(cfg.seed)
        np.random.seed(cfg.seed % 2**32)
        random.seed(cfg.seed)
        torch.set_num_threads(p.torch_threads)
        self._val_seed = cfg.seed * 7919 + 104_729   # the helper's env, if any, gets the next seed
        self.val_env = self._factory()(cfg.settings, seed=self._val_seed, **cfg.env_kwargs)
        self.n_obs = int(self.val_env.observation_spec["observation"].shape[-1])
        self.limit = float(self.val_env.action_spec.high.max())   # 70 deg, or a residual agent's bound
        base = getattr(self.val_env, "base_env", self.val_env)   # the workers' envs are made alike
        if cfg.randomization is not None and cfg.randomization.changes_bicycle() and not hasattr(base, "set_bicycle"):
            raise ValueError(f"the randomization changes the bicycle, but {type(base).__name__} has no "
                             "set_bicycle (randomize only noise_scale with this env)")
        self.obs_scale = observation_scale(cfg.settings, self.n_obs) if p.scale_observations else None
        self.sac = build_sac(self.n_obs, p, limit=self.limit, obs_scale=self.obs_scale, fast=cfg.compile_update)
        self.loss_fn = CompiledSACLoss(self.sac.loss, compile=True) if cfg.compile_update else None
        self.curriculum = Curriculum(cfg.n_dec, cfg.for_part, cfg.lerp)
        self.start_info = {"init_actor": None, "start_part": int(cfg.start_part)}
        if self._resume_data is None:
            self.curriculum.state.part = int(cfg.start_part)
            if cfg.init_actor is not None:
                self.start_info["init_actor"] = self._load_initial_actor(cfg.init_actor)
        self.schedule = ValidationSchedule(p.workers, cfg.n_max, cfg.min_gap)
        self.rb = self._make_buffer()
        self._mirror_signs = self._check_mirror_signs() if cfg.mirror_augment else None
        if self._resume_data is not None:
            self._restore(self._resume_data)
        if cfg.actor_lr is not None:  # after a restore, whose optimiser state holds the old rate
            for group in self.sac.optim_actor.param_groups:
                group["lr"] = float(cfg.actor_lr)
        self.actor_average = self._make_actor_average()
        self.det = deterministic_actor(self.n_obs, p.hidden, limit=self.limit, obs_scale=self.obs_scale)
        self._runs: dict[int, tuple[float, int]] = {}
        self._ep_done_rewards: list[float] = []
        self._ep_done_lens: list[int] = []
        self._loggers = self._make_loggers()
        self._val_helper = None
        if cfg.val_helper and cfg.val_rides > 1:  # started here: it builds its env while the run warms up
            self._val_helper = ValidationHelper(self._factory(), cfg.settings, self._val_seed + 1,
                                                cfg.env_kwargs, self.n_obs, p.hidden, self.obs_scale, self.limit)

    def _make_actor_average(self) -> AveragedModel | None:
        """The moving average of the actor's weights (``TrainConfig.actor_average``), restored on resume."""
        decay = self.cfg.actor_average
        if decay is None:
            return None
        average = AveragedModel(self.sac.actor_net, multi_avg_fn=get_ema_multi_avg_fn(float(decay)))
        saved = None if self._resume_data is None else self._resume_data.get("actor_average")
        if saved is not None:
            average.load_state_dict(saved)
        elif self._resume_data is not None:
            warnings.warn("resuming a run that kept no average of the actor: the average starts from the "
                          "current actor", RuntimeWarning, stacklevel=3)
        return average

    def judged_actor(self) -> nn.Module:
        """The actor network that validations ride and that snapshots, ``deployed.pt`` and the export
        hold: the moving average of the actor's weights with ``actor_average``, else the latest actor."""
        return self.sac.actor_net if self.actor_average is None else self.actor_average.module

    def _load_initial_actor(self, source: str) -> dict:
        """Load the actor network of ``source`` (checkpoint.initial_actor_state) into the learner."""
        state, info = ckpt.initial_actor_state(source)
        if info.get("settings") not in (None, self.cfg.settings):
            raise ckpt.CheckpointError(f"--init-actor {source!r} was trained with settings {info['settings']!r}, "
                                       f"not {self.cfg.settings!r}")
        if bool(info.get("residual_prior")) != bool(self.cfg.residual_lqr_deg):
            kind = "a residual agent's correction to the LQR" if info.get("residual_prior") else "an agent that steers alone"
            raise ckpt.CheckpointError(f"--init-actor {source!r} is {kind}; train it on with"
                                       f"{'' if info.get('residual_prior') else 'out'} --residual-lqr")
        own = self.sac.actor_net.state_dict()
        if set(state) != set(own) or any(tuple(state[k].shape) != tuple(v.shape) for k, v in own.items()):
            mine = {k: tuple(v.shape) for k, v in own.items()}
            theirs = {k: tuple(v.shape) for k, v in state.items()}
            raise ckpt.CheckpointError(f"--init-actor {source!r}: its network {theirs} does not fit the preset's "
                                       f"{self.preset.name!r} actor {mine} (hidden {list(self.preset.hidden)}, "
                                       f"{self.n_obs} observations)")
        with torch.no_grad():  # in place: the loss holds the same parameter tensors
            self.sac.actor_net.load_state_dict(state)
        return {k: info.get(k) for k in ("source", "steps", "seed")}

    def _check_mirror_signs(self) -> torch.Tensor:
        from whipple_rl.settings import mirror_signs

        signs = torch.tensor(mirror_signs(self.cfg.settings))
        if signs.numel() != self.n_obs:
            raise ValueError(f"mirror_augment: settings {self.cfg.settings!r} name {signs.numel()} observation "
                             f"entries but the env gives {self.n_obs}")
        return signs

    def _store(self, batch: TensorDict) -> None:
        """Add the batch's transitions (and their mirror images with mirror_augment) to the buffer."""
        n = self.preset.n_step
        data = batch.select(*REPLAY_KEYS) if n == 1 else \
            n_step_transitions(batch, n, self.preset.gamma).select(*REPLAY_KEYS, STEPS_KEY)
        if self._mirror_signs is not None:
            data = torch.cat([data.reshape(-1), mirror_transitions(data, self._mirror_signs).reshape(-1)])
        self.rb.extend(data)

    def _make_buffer(self):
        from torchrl.data import LazyMemmapStorage, LazyTensorStorage, ReplayBuffer
        from torchrl.data.replay_buffers.samplers import RandomSampler

        p = self.preset
        if self.cfg.save_buffer:
            # the memmap files the buffer works in; the checkpointed buffer is OUT/buffer (loaded on
            # resume), so files left here by an earlier start are stale (and memmap refuses to reuse them)
            scratch = self.out / ".buffer-scratch"
            if scratch.exists():
                shutil.rmtree(scratch)
            storage = LazyMemmapStorage(p.buffer_size, scratch_dir=str(scratch))
        else:
            storage = LazyTensorStorage(p.buffer_size)
        return ReplayBuffer(storage=storage, sampler=RandomSampler(), batch_size=p.batch_size)

    def _make_loggers(self) -> list:
        from torchrl.record.loggers import CSVLogger

        logs = self.out / "logs"
        loggers = [CSVLogger(exp_name="train", log_dir=str(logs))]
        try:
            import tensorboard  # noqa: F401
            from torchrl.record.loggers import TensorboardLogger

            loggers.append(TensorboardLogger(exp_name="tensorboard", log_dir=str(logs)))
        except Exception:  # TensorBoard is optional
            pass
        return loggers

    def _log(self, values: dict[str, float]) -> None:
        for lg in self._loggers:
            for k, v in values.items():
                if v is not None and math.isfinite(float(v)):
                    lg.log_scalar(k, float(v), step=self.steps)

    # -- state ----------------------------------------------------------------------------------
    def _restore(self, d: dict) -> None:
        mine = None if self.cfg.randomization is None else self.cfg.randomization.to_dict()
        if "randomization" in d and d["randomization"] != mine:   # older checkpoints have no entry
            raise ckpt.CheckpointError(f"the run in {str(self.out)!r} was trained with randomization "
                                       f"{d['randomization']}, not {mine}; resume with the same --randomize")
        self.sac.loss.load_state_dict(d["loss"])
        self.sac.optim_actor.load_state_dict(d["optim_actor"])
        self.sac.optim_critic.load_state_dict(d["optim_critic"])
        self.sac.optim_alpha.load_state_dict(d["optim_alpha"])
        self.curriculum.load_state_dict(d["curriculum"])
        self.schedule.load_state_dict(d["schedule"])
        c = d["counters"]
        self.steps, self.updates, self.episodes = int(c["steps"]), int(c["updates"]), int(c["episodes"])
        self.wall_before = float(c["wall_seconds"])
        self.time_update_s = float(c.get("time_update_s", 0.0))
        self.time_validation_s = float(c.get("time_validation_s", 0.0))
        self._time_collect_before = float(c.get("time_collect_s", 0.0))
        self.validations = list(d["validations"])
        self.deployed, self.best = d.get("deployed"), d.get("best")
        self.start_info = d.get("start") or {"init_actor": None, "start_part": 1}
        self.last_checkpoint_steps = self.steps
        ckpt.set_rng_state(d["rng"])
        buf = self.out / "buffer"
        if d.get("buffer") and buf.exists():
            self.rb.loads(buf)
        elif self.cfg.total_steps > self.steps:
            why = (f"its buffer folder {buf} is missing" if d.get("buffer") else
                   "the checkpoint holds none: the run was not started with --save-buffer")
            warnings.warn(f"resuming at step {self.steps} with an empty replay buffer ({why}); learning goes "
                          "on from fresh data only, which can set a long run back for a while (docs/training.md)",
                          RuntimeWarning, stacklevel=2)

    def _net_state(self) -> dict:
        return {k: v.detach().clone() for k, v in self.judged_actor().state_dict().items()}

    def _record(self, kind: str, steps: int, error: float | None, complete: bool) -> dict:
        return ckpt.deployed_record(self._net_state(), n_obs=self.n_obs, hidden=self.preset.hidden,
                                    limit=self.limit, settings=self.cfg.settings, preset=self.preset.name,
                                    steps=steps, seed=self.cfg.seed, deployed_kind=kind,
                                    curriculum_complete=complete, validation_error=error,
                                    residual_prior=RESIDUAL_PRIOR if self.cfg.residual_lqr_deg else None,
                                    residual_speed_power=self.cfg.residual_speed_power)

    def _params_finite(self) -> bool:
        return all(torch.isfinite(v).all() for v in self.sac.loss.state_dict().values()
                   if isinstance(v, torch.Tensor) and v.is_floating_point())

    def status_line(self, vals: dict | None = None) -> str:
        """One line on the run's state (what ``--no-progress`` prints instead of the bar): steps of the
        total, curriculum part, rates since the last log (``vals``), the last validation's mean error (e_i,
        a fraction of eta_y, and in m), entropy coefficient, elapsed run time and the time left at this
        session's mean rate."""
        cfg, vals = self.cfg, vals or {}
        part = f"part {self.curriculum.part}"
        if self.curriculum.complete:
            part += f" (curriculum complete at {self.curriculum.state.steps_to_end:,})"
        items = [f"step {self.steps:,}/{cfg.total_steps:,} ({100.0 * self.steps / max(1, cfg.total_steps):.0f} %)", part]
        if "env_steps_per_s" in vals:
            items.append(f"{vals['env_steps_per_s']:.0f} steps/s, {vals['updates_per_s']:.0f} updates/s")
        items.append("last validation " + ("-" if self._last_val is None else
                                           f"{self._last_val:.4f} ({self._last_val * cfg.eta_y:.3f} m)"))
        if "alpha" in vals:
            items.append(f"alpha {vals['alpha']:.3g}")
        elapsed = self.wall_seconds()
        session = time.perf_counter() - self._t_start
        left = ""
        if self._session_steps > 0 and session > 0:
            rest = max(0, cfg.total_steps - self.steps) * session / self._session_steps
            left = f", about {_hms(rest)} left"
        items.append(f"{_hms(elapsed)} run time{left}")
        return ", ".join(items)

    def wall_seconds(self) -> float:
        return self.wall_before + (time.perf_counter() - self._t_start)

    def _deployed_for_export(self) -> dict:
        if self.deployed is not None:
            return self.deployed
        if self.best is not None:
            return self.best
        return self._record("last_unvalidated", self.steps, None, self.curriculum.complete)

    def save_checkpoint(self) -> None:
        """Write checkpoint.pt, deployed.pt, summary.json (and the buffer when asked) atomically."""
        if not self._params_finite():
            raise _NaNLoss("parameters are not finite; checkpoint not written")
        data = {
            "format": ckpt.CHECKPOINT_FORMAT, "version": ckpt.VERSION,
            "settings": self.cfg.settings, "preset": self.preset.to_dict(), "seed": self.cfg.seed,
            "n_obs": self.n_obs,
            "loss": self.sac.loss.state_dict(),
            "optim_actor": self.sac.optim_actor.state_dict(),
            "optim_critic": self.sac.optim_critic.state_dict(),
            "optim_alpha": self.sac.optim_alpha.state_dict(),
            "curriculum": self.curriculum.state_dict(), "schedule": self.schedule.state_dict(),
            "counters": {"steps": self.steps, "updates": self.updates, "episodes": self.episodes,
                         "wall_seconds": self.wall_seconds(), "time_update_s": self.time_update_s,
                         "time_validation_s": self.time_validation_s, "time_collect_s": self._time_collect()},
            "validations": self.validations, "deployed": self.deployed, "best": self.best,
            "current_actor": self._record("checkpoint_current", self.steps, None, self.curriculum.complete),
            "rng": ckpt.rng_state(),
            "buffer": bool(self.cfg.save_buffer),
            "start": self.start_info,
            "randomization": None if self.cfg.randomization is None else self.cfg.randomization.to_dict(),
            "actor_average": None if self.actor_average is None else self.actor_average.state_dict(),
            "residual_lqr_deg": self.cfg.residual_lqr_deg,
            "residual_penalty": float(self.cfg.residual_penalty),
            "residual_speed_power": float(self.cfg.residual_speed_power),
        }
        if self.cfg.save_buffer:
            ckpt.save_buffer_atomic(self.rb, self.out / "buffer")
        ckpt.atomic_torch_save(data, self.out / ckpt.CHECKPOINT_NAME)
        ckpt.atomic_torch_save(self._deployed_for_export(), self.out / ckpt.DEPLOYED_NAME)
        self.last_checkpoint_steps = self.steps
        self.write_summary("running")

    def _validation_gap(self) -> int:
        """Least steps between two validations now: ``min_gap``, or ``min_gap_complete`` (when set)
        once the curriculum is complete."""
        cfg = self.cfg
        if self.curriculum.complete and cfg.min_gap_complete is not None:
            return int(cfg.min_gap_complete)
        return int(cfg.min_gap)

    def _time_collect(self) -> float:
        return getattr(self, "_time_collect_before", 0.0) + (self.collection.wait_s if getattr(self, "collection", None) else 0.0)

    def summary(self, status: str) -> dict:
        session_wall = max(1e-9, time.perf_counter() - self._t_start)
        dep = self._deployed_for_export() if hasattr(self, "sac") else None
        return {
            "status": status, "settings": self.cfg.settings, "preset": self.preset.name,
            "preset_fields": self.preset.to_dict(), "seed": self.cfg.seed, "command": self.cfg.command, "mirror_augment": bool(self.cfg.mirror_augment),
            "randomization": None if self.cfg.randomization is None else self.cfg.randomization.to_dict(),
            "start": getattr(self, "start_info", None), "critic_warmup": int(self.cfg.critic_warmup),
            "actor_lr": self.cfg.actor_lr, "actor_average": self.cfg.actor_average,
            "residual_lqr_deg": self.cfg.residual_lqr_deg, "residual_penalty": float(self.cfg.residual_penalty),
            "residual_speed_power": float(self.cfg.residual_speed_power),
            "validation_gap": int(self.cfg.min_gap), "validation_gap_after_curriculum": self.cfg.min_gap_complete,
            "validation_speeds": self.cfg.val_speeds, "speed_sampling": self.cfg.speed_sampling,
            "steps": self.steps, "updates": self.updates, "episodes": self.episodes,
            "curriculum_part": self.curriculum.part, "curriculum_complete": self.curriculum.complete,
            "steps_to_curriculum_end": self.curriculum.state.steps_to_end,
            "curriculum_advances": self.curriculum.state.advances,
            "wall_seconds": round(self.wall_seconds(), 3),
            "env_steps_per_s": round(self._session_steps / session_wall, 3),
            "updates_per_s": round(self._session_updates / session_wall, 3),
            "profile_seconds": {"waiting_for_env": round(self._time_collect(), 3),
                                "updates": round(self.time_update_s, 3),
                                "validation": round(self.time_validation_s, 3),
                                "compile": round(self.time_first_update_s, 3) if self.cfg.compile_update else 0.0},
            "compile_update": bool(self.cfg.compile_update),
            "last_checkpoint_steps": self.last_checkpoint_steps,
            "deployed": None if dep is None else {k: dep[k] for k in ("deployed_kind", "steps", "validation_error",
                                                                       "curriculum_complete")},
            "validations": self.validations,
        }

    def write_summary(self, status: str) -> dict:
        s = self.summary(status)
        ckpt.atomic_write_text(json.dumps(s, indent=1), self.out / "summary.json")
        return s

    # -- validation -----------------------------------------------------------------------------
    def validate(self) -> list[float]:
        """Up to 10 rides of 30 s from fresh random resets with the deterministic actor; errors e_i.

        With ``val_early_stop`` (default) the validation ends at the first ride with e_i > eta_e: the
        validation has failed then whatever the other rides give, so the decision is the paper's and
        an agent that is not there yet costs one or a few rides instead of ten (validation took a
        third of the wall time of a run without it)."""
        cfg = self.cfg
        t0 = time.perf_counter()
        self.det.net.load_state_dict(self.judged_actor().state_dict())
        ranges = ride_ranges(self.curriculum.ranges(self.steps), cfg.val_rides, cfg.val_speeds)
        if self._val_helper is not None:  # half the rides here, half in the helper, at the same time
            errors = self._val_helper.validate(self.val_env, self.det, ranges, cfg.val_rides, cfg.val_ride_steps,
                                               cfg.distance_key, cfg.eta_y, cfg.eta_e, cfg.val_early_stop)
        else:
            errors = validation_errors(self.val_env, self.det, cfg.val_rides, cfg.val_ride_steps, cfg.distance_key,
                                       cfg.eta_y, cfg.eta_e, early_stop=cfg.val_early_stop, ranges=ranges)
        self.time_validation_s += time.perf_counter() - t0
        return errors

    def _do_validation(self) -> None:
        errors = self.validate()
        success = validation_success(errors, self.cfg.eta_e)
        part = self.curriculum.part
        event = self.curriculum.on_validation(self.steps, success)
        self.schedule.validated(self.steps)
        mean_e = float(np.mean(errors))
        self.validations.append({"step": self.steps, "wall_seconds": round(self.wall_seconds(), 1), "part": part,
                                 "errors": [round(e, 5) for e in errors], "mean_error": round(mean_e, 5),
                                 "success": success, "event": event})
        if success and self.curriculum.complete:
            self.deployed = self._record("curriculum_complete", self.steps, mean_e, True)
            if self.cfg.keep_validated:
                folder = self.out / VALIDATED_DIR
                folder.mkdir(exist_ok=True)
                ckpt.atomic_torch_save(self.deployed, folder / f"step-{self.steps:09d}.pt")
        if not self.curriculum.complete and better_fallback(part, mean_e, self.best):
            self.best = self._record("best_validation_curriculum_incomplete", self.steps, mean_e, False)
            self.best["validation_part"] = part
        self._log({"validation/mean_error": mean_e, "validation/rides": len(errors),
                   "validation/successes": sum(e <= self.cfg.eta_e for e in errors),
                   "curriculum/part": self.curriculum.part})
        self._last_val = mean_e

    # -- learning -------------------------------------------------------------------------------
    def _update(self) -> None:
        def stop(out):
            raise _NaNLoss(f"non-finite loss at step {self.steps}, update {self.updates}: "
                           f"actor {out['loss_actor'].item()}, qvalue {out['loss_qvalue'].item()}, "
                           f"alpha {out['loss_alpha'].item()}")

        first = self._session_updates == 0
        t0 = time.perf_counter()
        update_actor = self.updates >= self.cfg.critic_warmup
        out = sac_update(self.sac, self.rb.sample(), on_nonfinite=stop, update_actor=update_actor,
                         loss_fn=self.loss_fn)
        if self.actor_average is not None and update_actor:
            self.actor_average.update_parameters(self.sac.actor_net)
        if first:  # with compile_update: the compilation
            self.time_first_update_s = time.perf_counter() - t0
        self.updates += 1
        self._session_updates += 1
        self._loss_acc.append(tuple(float(out[k].detach()) for k in ("loss_actor", "loss_qvalue", "loss_alpha",
                                                                        "alpha")))

    # -- the loop's bookkeeping: episodes, curriculum ranges, log points ------------------------
    def _track(self, batch: TensorDict) -> None:
        """Episode statistics and failure-free runs, per trajectory id (a failure ends a trajectory,
        so its length so far is its failure-free run)."""
        ids = batch["collector", "traj_ids"].reshape(-1).tolist()
        r = batch["next", "reward"].reshape(-1).tolist()
        d = batch["next", "done"].reshape(-1).tolist()
        f = batch["next", "terminated"].reshape(-1).tolist()
        runs = self._runs
        longest = 0
        for tid, ri, di, fi in zip(ids, r, d, f):
            ret, n = runs.get(tid, (0.0, 0))
            ret, n = ret + ri, n + 1
            if not fi:
                longest = max(longest, n)
            if di:
                self._ep_done_rewards.append(ret)
                self._ep_done_lens.append(n)
                self.episodes += 1
                runs.pop(tid, None)
            else:
                runs[tid] = (ret, n)
        self.schedule.observe_run(longest)

    def _learning_allowed(self) -> bool:
        need = self.preset.batch_size if self._resume_data is not None else max(
            self.preset.batch_size, self.preset.init_random_frames)
        return len(self.rb) >= need

    def _ranges_spec(self):
        c, st = self.curriculum, self.steps
        if c.widening(st):
            return c.ranges(st), (c.part - 1, c.part, c.widen_fraction(st))
        return c.ranges(st), (c.part, c.part, 1.0)

    def _follow_ranges(self, ranges_key):
        """Hand the collection new reset ranges when the curriculum's ranges changed since
        ``ranges_key``; returns the current key."""
        key = self.curriculum.ranges_key(self.steps)
        if key != ranges_key:
            self.collection.set_ranges(self._ranges_spec())
        return key

    def _log_progress(self, batch: TensorDict, bar) -> None:
        """A log point: rates since the last one, episode and loss means, the bar's postfix, and with
        the bar off a status line at most every ``status_every_s`` seconds."""
        cfg = self.cfg
        now = time.perf_counter()
        last_t, last_steps, last_updates = self._last_log
        dt = max(1e-9, now - last_t)
        vals = {"env_steps_per_s": (self.steps - last_steps) / dt,
                "updates_per_s": (self.updates - last_updates) / dt,
                "curriculum/part": self.curriculum.part,
                "buffer_size": len(self.rb)}
        if self._ep_done_rewards:
            vals["episode/reward"] = float(np.mean(self._ep_done_rewards))
            vals["episode/length"] = float(np.mean(self._ep_done_lens))
            self._ep_done_rewards, self._ep_done_lens = [], []
        vals["reward/mean_step"] = float(batch["next", "reward"].mean())
        if self._loss_acc:
            a = np.mean(np.asarray(self._loss_acc), axis=0)
            vals.update({"loss/actor": a[0], "loss/qvalue": a[1], "loss/alpha": a[2], "alpha": a[3]})
            self._loss_acc = []
        self._log(vals)
        self._last_log = (now, self.steps, self.updates)
        bar.set_postfix(part=self.curriculum.part, val_e=self._last_val, sps=round(vals["env_steps_per_s"]),
                        ups=round(vals["updates_per_s"]), refresh=False)
        if (not cfg.progress and cfg.status_every_s is not None
                and now - self._last_status_t >= cfg.status_every_s):
            print(self.status_line(vals), flush=True)
            self._last_status_t = now

    # -- the loop -------------------------------------------------------------------------------
    def run(self) -> TrainResult:
        with _ctrl_c_requests_stop(self):
            return self._run()

    def _run(self) -> TrainResult:
        from tqdm import tqdm

        self._t_start = time.perf_counter()
        self._setup()
        cfg, p = self.cfg, self.preset
        self._last_val = self.validations[-1]["mean_error"] if self.validations else None
        random_frames = 0 if self.steps > 0 else p.init_random_frames
        seed_base = (cfg.seed * 100_003 + self.steps) % (2**31 - p.workers)
        self.collection = Collection(cfg, self.sac.actor, self.sac.actor_net, self.n_obs, seed_base,
                                     random_frames, self.out, self.obs_scale)
        self._loss_acc: list[tuple] = []
        credit = 0.0
        next_ckpt = (self.steps // cfg.checkpoint_every + 1) * cfg.checkpoint_every
        next_log = self.steps + cfg.log_every
        self._last_log = (time.perf_counter(), self.steps, self.updates)
        self._last_status_t = self._last_log[0]
        bar = tqdm(total=cfg.total_steps, initial=self.steps, disable=not cfg.progress, unit="step",
                   dynamic_ncols=True, mininterval=1.0, desc=f"{cfg.settings} s{cfg.seed}")
        status, code = "done", EXIT_OK
        ranges_key = self.curriculum.ranges_key(self.steps)
        try:
            if self.steps < cfg.total_steps:
                with workers_ignore_stop_signals():
                    self.collection.start(self._ranges_spec())
            while self.steps < cfg.total_steps:
                if self.stop_requested:
                    raise KeyboardInterrupt
                # collect a batch and store it
                batch = self.collection.next_batch()
                n = batch.numel()
                self.steps += n
                self._session_steps += n
                bar.update(n)
                self._store(batch)
                self._track(batch)
                # learn: utd updates per environment step, then the collector's actor gets the weights
                if self._learning_allowed():
                    credit += n * p.utd
                    t0 = time.perf_counter()
                    while credit >= 1.0:
                        self._update()
                        credit -= 1.0
                    self.time_update_s += time.perf_counter() - t0
                    self.collection.sync_weights()
                # follow the curriculum; validate when due (a validation can move the curriculum)
                ranges_key = self._follow_ranges(ranges_key)
                self.schedule.min_gap = self._validation_gap()
                if self.schedule.due(self.steps, self.curriculum.widening(self.steps)):
                    self._do_validation()
                    ranges_key = self._follow_ranges(ranges_key)
                for cb in self.callbacks:
                    cb(self)
                # log and checkpoint
                if self.steps >= next_log:
                    self._log_progress(batch, bar)
                    next_log = self.steps + cfg.log_every
                if self.steps >= next_ckpt:
                    self.save_checkpoint()
                    next_ckpt = (self.steps // cfg.checkpoint_every + 1) * cfg.checkpoint_every
            self.save_checkpoint()
        except KeyboardInterrupt:
            status = "interrupted"
            bar.write(f"interrupted at step {self.steps}: writing a checkpoint to {self.out}")
            self.save_checkpoint()
        except _NaNLoss as exc:
            status, code = "nan_loss", EXIT_NAN
            bar.write(f"stopping: {exc}. The last good checkpoint (step {self.last_checkpoint_steps}) "
                      f"in {self.out} was kept.")
        finally:
            bar.close()
            self.collection.close()
            try:
                self.val_env.close()
            except Exception:
                pass
            if self._val_helper is not None:
                self._val_helper.close()
        if status != "nan_loss" and cfg.export:
            self._export()
        summary = self.write_summary(status)
        return TrainResult(status, code, summary)

    def _export(self) -> None:
        """Write the deployed actor to ``OUT/policy.pt`` (a failed export warns; the run is kept)."""
        meta = {"training_steps": self.steps, "training_wall_seconds": round(self.wall_seconds(), 1),
                "steps_to_curriculum_end": self.curriculum.state.steps_to_end}
        if self.cfg.command:
            meta["command"] = self.cfg.command
        if self.cfg.randomization is not None:
            meta["randomization"] = self.cfg.randomization.to_dict()
        if self.cfg.residual_lqr_deg:
            meta["residual_lqr_deg"] = self.cfg.residual_lqr_deg
            meta["residual_penalty"] = float(self.cfg.residual_penalty)
        try:
            ckpt.export_deployed(self._deployed_for_export(), self.cfg.settings, self.out / "policy.pt", meta,
                                 symmetrize=self.cfg.export_symmetrize, speed_power=self.cfg.export_speed_power)
        except Exception as exc:  # export problems must not lose the run
            print(f"warning: export of policy.pt failed: {exc}")


def _hms(seconds: float) -> str:
    """``3725.0`` -> ``"1:02:05"``."""
    seconds = int(round(max(0.0, float(seconds))))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def train(cfg: TrainConfig, callbacks: list[Callable[[Trainer], None]] | None = None) -> TrainResult:
    """Run (or resume) one training run; returns its status, exit code and summary."""
    return Trainer(cfg, callbacks).run()
