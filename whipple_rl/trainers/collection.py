"""Experience collection for the training loop: the collector, its workers' envs, and stopping.

``Collection`` runs a TorchRL collector in one of the preset's modes (``preset.collector``):
"parallel" (a ``Collector`` over a ``ParallelEnv`` of ``preset.workers`` worker processes;
collection and updates alternate), "thread" (the same collector in a background thread with its own
actor copy) or "multiasync" (TorchRL ``MultiAsyncCollector``: worker processes run env and policy and
hand over whole batches while the main process learns; curriculum ranges reach them through
``sync.SharedCurriculum``). Each worker's env is ``worker_env``: only the keys learning needs leave
it. Worker processes start with SIGINT and SIGTERM ignored (``workers_ignore_stop_signals``), so
that a Ctrl-C or a scheduler's SIGTERM reaches only the main process, which stops them itself.
"""
from __future__ import annotations

import functools
import queue
import signal
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import torch
from tensordict import TensorDict

from .agent import build_actor

#: the keys of a collected batch the loop reads (the replay buffer's, and the trajectory ids)
KEEP_KEYS = ["observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
             ("next", "terminated"), ("collector", "traj_ids")]
#: the keys of a transition in the replay buffer
REPLAY_KEYS = KEEP_KEYS[:-1]


def default_env_factory(settings: str, seed: int | None = None, **kwargs):
    """``whipple_rl.envs.make_env`` with ``keys=TRAINING_KEYS`` unless ``kwargs`` give keys (imported
    late): the workers' and the validation's envs emit only what training reads, so the base env
    skips the front contact's path search and each step builds and copies fewer entries."""
    from whipple_rl.envs import TRAINING_KEYS, make_env

    kwargs.setdefault("keys", TRAINING_KEYS)
    return make_env(settings, seed=seed, **kwargs)


def run_env_factory(cfg):
    """The env factory of a run's ``TrainConfig``: ``cfg.env_factory`` (default ``default_env_factory``),
    wrapped in ``residual.ResidualEnvFactory`` (with ``cfg.residual_penalty`` and ``cfg.residual_speed_power``)
    when ``cfg.residual_lqr_deg`` is set."""
    factory = cfg.env_factory or default_env_factory
    if cfg.residual_lqr_deg is None:
        return factory
    from .residual import ResidualEnvFactory

    return ResidualEnvFactory(factory, float(cfg.residual_lqr_deg), float(cfg.residual_penalty),
                              float(cfg.residual_speed_power))


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def sigint(handler, also=()):
    """SIGINT (and the signals ``also``, e.g. ``(signal.SIGTERM,)``) handled by ``handler`` (a function
    or ``signal.SIG_IGN``) inside the block, the previous handlers restored after it; nothing changes
    outside the main thread (signal handlers can be set nowhere else)."""
    if not _in_main_thread():
        yield
        return
    signums = (signal.SIGINT, *also)
    previous = [signal.signal(signum, handler) for signum in signums]
    try:
        yield
    finally:
        for signum, handler_before in zip(signums, previous):
            signal.signal(signum, handler_before)


@contextmanager
def workers_ignore_stop_signals():
    """Worker processes started inside the block start with SIGINT and SIGTERM ignored (inherited
    through fork and exec; Python keeps an ignored signal ignored), so that a Ctrl-C to the process
    group, or a SIGTERM to all of a job's processes (what batch schedulers send), reaches only the
    main process, which stops the workers itself (workers that die first can leave the main process
    waiting for their data). The collector's close still ends them: TorchRL kills a worker that does
    not exit after its terminate.

    The signals are ignored in this process only while each ``Process.start()`` runs (the fork, or
    fork and exec), not for the whole block: the block also waits for the workers to build their
    envs, seconds on a loaded machine, and a stop in that wait must still reach the run's handler."""
    import multiprocessing.process as mp_process

    original = mp_process.BaseProcess.start

    def start(process):
        with sigint(signal.SIG_IGN, also=(signal.SIGTERM,)):   # no change outside the main thread
            return original(process)

    mp_process.BaseProcess.start = start
    try:
        yield
    finally:
        mp_process.BaseProcess.start = original


def worker_env(factory, settings, seed, env_kwargs, shared=None, for_part=None, lerp=None, randomization=None):
    """An env for a collector worker: only the keys learning needs leave it (less copying between
    processes); with ``shared``, a ``CurriculumSync`` transform applies the published ranges; with
    ``randomization`` (a ``DomainRandomization``), ``RandomizeRides`` draws each ride's bicycle,
    drive, pushes and noise scale (seeded from ``seed``) and ``SensorNoise`` noises the observation."""
    from torchrl.envs import Compose, SelectTransform, TransformedEnv

    from .sync import CurriculumSync

    env = factory(settings, seed=seed, **env_kwargs)
    transforms = [SelectTransform("observation", "reward", "done", "terminated", "truncated")]
    if randomization is not None:
        from whipple_rl.scenarios import sensor_std
        from whipple_rl.settings import feature_names
        from whipple_rl.transforms import SensorNoise

        from .randomization import RandomizeRides

        noise = None
        if randomization.noise_scale[1] > 0:
            noise = SensorNoise([sensor_std(n) for n in feature_names(settings)], seed=seed)
        transforms[:0] = [RandomizeRides(randomization, seed, noise)] + ([noise] if noise is not None else [])
    if shared is not None:
        transforms.insert(0, CurriculumSync(shared, for_part, lerp))
    return TransformedEnv(env, Compose(*transforms))


class Collection:
    """Experience collection in one of the preset's modes ("parallel", "thread", "multiasync"):
    ``start`` it with the first curriculum ranges, take ``next_batch()``, hand new ranges with
    ``set_ranges`` and new weights with ``sync_weights``, ``close`` it at the end.

    ``cfg`` is the run's ``trainer.TrainConfig`` (preset, settings, env factory and kwargs,
    curriculum functions); ``train_actor`` / ``actor_net_train`` the learner's actor and its network."""

    def __init__(self, cfg, train_actor, actor_net_train, n_obs: int, seed_base: int,
                 random_frames: int, out: Path, obs_scale=None) -> None:
        p = cfg.preset
        self.mode = p.collector
        self.workers = p.workers
        self.overlap = self.mode == "thread"
        self.train_net = actor_net_train
        self.wait_s = 0.0
        self._pending_ranges = None
        self._queue: queue.Queue = queue.Queue(maxsize=2)
        self._stop = threading.Event()
        self._thread = None
        self.collector = None
        self.env = None
        factory = run_env_factory(cfg)
        env_kwargs = dict(cfg.env_kwargs)
        if cfg.speed_sampling != "uniform":   # the training rides only (the validation env draws uniformly)
            env_kwargs["speed_sampling"] = cfg.speed_sampling
        common = dict(frames_per_batch=p.frames_per_batch, total_frames=-1,
                      init_random_frames=random_frames or None)
        if self.mode == "multiasync":
            from torchrl.collectors import MultiAsyncCollector

            from .sync import SharedCurriculum

            self.shared = SharedCurriculum(out / ".curriculum.shm", create=True)
            fns = [functools.partial(worker_env, factory, cfg.settings, seed_base + i, env_kwargs,
                                     self.shared, cfg.for_part, cfg.lerp, cfg.randomization)
                   for i in range(p.workers)]
            from torchrl.weight_update import SharedMemWeightSyncScheme

            # atomic: the workers copy new weights at sync_weights() (after each batch of updates)
            # while no policy call runs, so a policy call never reads half of an optimizer step
            schemes = {"policy": SharedMemWeightSyncScheme(atomic=True)}
            self._make = lambda: MultiAsyncCollector(fns, train_actor, weight_sync_schemes=schemes, **common)
            return
        from torchrl.collectors import Collector
        from torchrl.envs import ParallelEnv

        fns = [functools.partial(worker_env, factory, cfg.settings, seed_base + i, env_kwargs,
                                 randomization=cfg.randomization) for i in range(p.workers)]
        self.env = fns[0]() if p.workers == 1 else ParallelEnv(p.workers, fns, mp_start_method="spawn")
        if self.overlap:  # the collector thread gets its own copy of the actor
            policy, self.net = build_actor(n_obs, p.hidden, float(train_actor.spec["action"].high.max()), obs_scale)
            self.net.load_state_dict(actor_net_train.state_dict())
        else:
            policy, self.net = train_actor, actor_net_train
        self._make = lambda: Collector(self.env, policy, auto_register_policy_transforms=False, **common)

    def start(self, ranges_spec) -> None:
        self.set_ranges(ranges_spec)
        if self.mode != "multiasync":
            self._apply_ranges()
        self.collector = self._make()
        self._iter = iter(self.collector)
        if self.overlap:
            self._thread = threading.Thread(target=self._run, name="collector", daemon=True)
            self._thread.start()

    def set_ranges(self, spec) -> None:
        """spec = (ranges object, (part_from, part_to, frac))."""
        if self.mode == "multiasync":
            a, b, frac = spec[1]
            self.shared.publish(a, b, frac)
            return
        self._pending_ranges = spec[0]
        if not self.overlap:
            self._apply_ranges()

    def _apply_ranges(self) -> None:
        r, self._pending_ranges = self._pending_ranges, None
        if r is not None:
            if self.workers > 1 and getattr(self.env, "is_closed", False):
                with workers_ignore_stop_signals():   # restarted workers must ignore the stop signals too
                    self.env.start()
            self.env.set_reset_ranges(r)

    def sync_weights(self) -> None:
        if self.mode == "multiasync":
            self.collector.update_policy_weights_()
        elif self.overlap:
            with torch.no_grad():
                for dst, src in zip(self.net.parameters(), self.train_net.parameters()):
                    dst.copy_(src)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._apply_ranges()
                batch = next(self._iter).select(*KEEP_KEYS).clone()
                while not self._stop.is_set():
                    try:
                        self._queue.put(batch, timeout=0.2)
                        break
                    except queue.Full:
                        continue
        except BaseException as exc:  # hand it to the main thread
            self._queue.put(exc)

    def next_batch(self) -> TensorDict:
        """The next batch, flattened to [frames] (time order within each trajectory)."""
        t0 = time.perf_counter()
        if self.overlap:
            item = self._queue.get()
            if isinstance(item, BaseException):
                raise RuntimeError(f"collector thread failed: {item!r}") from item
            batch = item
        else:
            batch = next(self._iter).select(*KEEP_KEYS).clone()
        self.wait_s += time.perf_counter() - t0
        return batch.reshape(-1)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=30)
        try:
            if self.collector is not None:
                self.collector.shutdown()
        except Exception:
            pass
        try:
            if self.env is not None and not getattr(self.env, "is_closed", True):
                self.env.close()
        except Exception:
            pass
