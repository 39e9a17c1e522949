"""SAC hyper-parameter presets, as data.

``paper``: Haarnoja et al. (2018) as used by the paper (2 x 256 ReLU, lr 3e-4, batch 256, gamma 0.99,
tau 0.005, buffer 1e6, one update per environment step).
``fast``: the default for this 2-core CPU machine, chosen by measurement (see docs/training.md):
smaller networks and fewer updates per environment step, because one SAC update on the CPU costs far
more than one environment step.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any


COLLECTORS = ("parallel", "thread", "multiasync")


@dataclass(frozen=True)
class Preset:
    """SAC hyper-parameters.

    hidden: widths of the hidden layers of the actor and of each of the two Q networks.
    lr: Adam learning rate of actor, critics and entropy coefficient.
    batch_size: transitions per update.
    gamma: discount per control step (0.05 s).
    tau: soft target update rate (per update).
    buffer_size: replay buffer capacity (transitions).
    utd: updates per environment step (update-to-data ratio); 1.0 = one update per step.
    frames_per_batch: environment steps collected (over all workers) between rounds of updates.
    init_random_frames: steps with uniformly random actions before learning starts.
    workers: environment worker processes (ParallelEnv); 1 = the env runs in the main process.
    alpha_init: initial entropy coefficient (tuned automatically, target entropy -dim(action)).
    collector: how experience is collected (overlap of collection and learning):
        "parallel": a TorchRL ``Collector`` over a ``ParallelEnv`` of ``workers`` processes, collection
        and updates alternate; "thread": the same collector in a background thread (overlapped);
        "multiasync": a TorchRL ``MultiAsyncCollector`` with ``workers`` processes that each run
        env and policy copy and hand over whole batches (overlapped, no per-step IPC).
        With workers == 1 the env runs in the main process ("parallel") or one worker process.
    torch_threads: intra-op threads of the learner.
    scale_observations: actor and critics start with a fixed per-feature input scale
        (``agent.observation_scale``: positions / 100 m, wheel angles / pi, wheel rate / 10 rad/s).
    target_entropy: the entropy (nats) the automatic entropy tuning holds the policy at; None is
        SAC's default -dim(action) = -1. The policy's density is over the steering set angle in rad,
        so near zero steering -1 means a standard deviation of about 5 deg, -3 about 0.7 deg
        (``agent.steer_std_at_entropy``).
    critic_layer_norm: each hidden layer of the two Q networks is Linear -> LayerNorm -> ReLU instead of
        Linear -> ReLU (as in DroQ and CrossQ-style critics); the actor is unchanged. False: the paper's.
    n_step: transitions span up to this many control steps (``trainers.nstep``): the critics' target is
        the discounted reward of n steps plus gamma^n times the value n steps on; 1 is SAC's (the paper's).
    crossq: CrossQ (Bhatt et al., ICLR 2024) instead of SAC's target networks: TorchRL's ``CrossQLoss``
        (no target critics: the current and the next (observation, action) pass the critics as one
        batch), critics with batch renormalisation (``agent.CROSSQ_WARMUP_UPDATES``), Adam with
        beta1 = 0.5; the actor, the entropy tuning, the widths and the learning rate stay. Not with
        ``critic_layer_norm`` (one normalisation of the critics) nor with ``--compile``.
    """

    name: str
    hidden: tuple[int, ...] = (256, 256)
    lr: float = 3e-4
    batch_size: int = 256
    gamma: float = 0.99
    tau: float = 0.005
    buffer_size: int = 1_000_000
    utd: float = 1.0
    frames_per_batch: int = 100
    init_random_frames: int = 5000
    workers: int = 2
    alpha_init: float = 1.0
    collector: str = "parallel"
    torch_threads: int = 1
    scale_observations: bool = True
    target_entropy: float | None = None
    critic_layer_norm: bool = False
    n_step: int = 1
    crossq: bool = False

    def __post_init__(self) -> None:
        if not self.hidden or any(int(h) <= 0 for h in self.hidden):
            raise ValueError(f"hidden must be positive layer widths, got {self.hidden!r}")
        for name in ("lr", "gamma", "tau", "utd", "alpha_init"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0 < self.gamma < 1 or not 0 < self.tau <= 1:
            raise ValueError(f"gamma must be in (0, 1) and tau in (0, 1], got {self.gamma}, {self.tau}")
        for name in ("batch_size", "buffer_size", "frames_per_batch", "workers", "torch_threads", "n_step"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if isinstance(self.n_step, bool) or int(self.n_step) != self.n_step:
            raise ValueError(f"n_step must be an int >= 1, got {self.n_step!r}")
        if self.frames_per_batch % self.workers:
            raise ValueError(f"frames_per_batch ({self.frames_per_batch}) must be a multiple of "
                             f"workers ({self.workers})")
        if self.collector not in COLLECTORS:
            raise ValueError(f"collector must be one of {COLLECTORS}, got {self.collector!r}")
        if self.target_entropy is not None and not math.isfinite(float(self.target_entropy)):
            raise ValueError(f"target_entropy must be a finite number of nats or None, got {self.target_entropy!r}")
        if self.crossq and self.critic_layer_norm:
            raise ValueError("crossq and critic_layer_norm both normalise the critics (batch renormalisation, "
                             "LayerNorm): choose one")
        if self.init_random_frames < 0:
            raise ValueError(f"init_random_frames must be >= 0, got {self.init_random_frames}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (hidden as a list)."""
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Preset":
        d = dict(d)
        d["hidden"] = tuple(d["hidden"])
        d.setdefault("target_entropy", None)  # runs saved before these fields existed
        d.setdefault("critic_layer_norm", False)
        d.setdefault("n_step", 1)
        d.setdefault("crossq", False)
        return cls(**d)

    def with_(self, **changes: Any) -> "Preset":
        """A copy with some fields changed (e.g. for tests)."""
        return replace(self, **changes)


PRESETS: dict[str, Preset] = {
    "paper": Preset("paper", hidden=(256, 256), lr=3e-4, batch_size=256, gamma=0.99, tau=0.005,
                    buffer_size=1_000_000, utd=1.0, frames_per_batch=2, init_random_frames=5000,
                    workers=2, collector="parallel", torch_threads=2),
    # chosen by measurement on 2 cores, see docs/training.md
    "fast": Preset("fast", hidden=(128, 128), lr=3e-4, batch_size=256, gamma=0.99, tau=0.005,
                   buffer_size=1_000_000, utd=0.25, frames_per_batch=200, init_random_frames=5000,
                   workers=2, collector="multiasync", torch_threads=1),
}


def get_preset(name: str) -> Preset:
    """The preset called ``name`` (ValueError listing the valid names)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; choose one of: {', '.join(PRESETS)}") from None
