"""``make_parallel_env``: a TorchRL ParallelEnv of transformed Whipple envs, tuned for few cores.

TorchRL 0.15's ParallelEnv (shared-memory buffers) waits for its workers by spin-polling shared
flags, so the parent process burns a whole core while the workers simulate. On a machine with as
many cores as workers that halves what the workers get. ``PoliteParallelEnv`` changes two waits:

* the parent sleeps for most of the time the previous wait took, then polls the flags with
  ``os.sched_yield()`` between polls (so a worker on its core runs first) for up to
  ``PARENT_SPIN_S``, then in short naps;
* each worker, between two commands, polls its pipe with ``os.sched_yield()`` for up to
  ``WORKER_SPIN_S`` before it blocks. A step that follows a blocking wait ran slower on the
  2-core machine this was measured on (its core had gone idle); spinning workers took
  ``parallel_env_steps_per_s`` from 0.6-1.1 x to 1.2-1.3 x one env (docs/environment.md).
  ``worker_spin_s=0`` turns it off.
"""
from __future__ import annotations

import functools
import multiprocessing.connection
import os
import time
from typing import Optional

from torchrl.envs import ParallelEnv

from .factory import make_env

#: seconds between polls of the workers' done flags once the parent has spun PARENT_SPIN_S
POLL_SLEEP_S = 5e-5
#: seconds the parent polls with sched_yield after its first nap, before it naps POLL_SLEEP_S
PARENT_SPIN_S = 0.002
#: seconds a worker polls its command pipe with sched_yield before it blocks (0: block at once)
WORKER_SPIN_S = 0.01
#: the first nap lasts this fraction of the previous wait (capped at MAX_FIRST_NAP_S)
FIRST_NAP_FRACTION = 0.8
MAX_FIRST_NAP_S = 0.02


_blocking_poll = multiprocessing.connection.Connection.poll


def _spinning_poll(spin_s: float):
    """A ``Connection.poll`` that, for a blocking poll, first polls without blocking for up to
    ``spin_s`` seconds, yielding the core between polls."""

    def poll(self, timeout=0.0):
        if spin_s > 0 and (timeout is None or timeout > 0):
            deadline = time.perf_counter() + spin_s
            while True:
                if _blocking_poll(self, 0):
                    return True
                if time.perf_counter() >= deadline:
                    break
                os.sched_yield()
        return _blocking_poll(self, timeout)

    return poll


class _SpinningWorker:
    """Wraps an env factory: called in a process other than the one that made the ParallelEnv (a
    worker), it first makes that process's pipe waits spin (``_spinning_poll``). Picklable.
    (No attribute may be called ``fn`` or ``kwargs``: TorchRL's ``CloudpickleWrapper`` copies this
    object's ``__dict__`` onto itself and would call the inner factory directly.)"""

    def __init__(self, env_factory, creator_pid: int, spin_s: float) -> None:
        self.env_factory, self.creator_pid, self.spin_s = env_factory, int(creator_pid), float(spin_s)

    def __call__(self, *args, **kwargs):
        if os.getpid() != self.creator_pid and self.spin_s > 0:
            multiprocessing.connection.Connection.poll = _spinning_poll(self.spin_s)
        return self.env_factory(*args, **kwargs)


class PoliteParallelEnv(ParallelEnv):
    """ParallelEnv for few cores (module docstring): the parent naps 80 % of the previous wait, then
    polls with sched_yield for up to PARENT_SPIN_S, then naps POLL_SLEEP_S between polls; workers
    poll their pipe with sched_yield for up to ``worker_spin_s`` (default WORKER_SPIN_S) before
    blocking. All other arguments as TorchRL's ``ParallelEnv``."""

    _last_wait_s = 0.0

    def __init__(self, num_workers, create_env_fn, *args, worker_spin_s: float = WORKER_SPIN_S, **kwargs):
        if not float(worker_spin_s) >= 0.0:
            raise ValueError(f"worker_spin_s must be >= 0, got {worker_spin_s!r}")
        if float(worker_spin_s) > 0:
            pid = os.getpid()
            if isinstance(create_env_fn, (list, tuple)):
                create_env_fn = [_SpinningWorker(f, pid, worker_spin_s) for f in create_env_fn]
            else:
                create_env_fn = _SpinningWorker(create_env_fn, pid, worker_spin_s)
        super().__init__(num_workers, create_env_fn, *args, **kwargs)

    def _wait_for_workers(self, workers_range):
        if not self._use_buffers:
            return super()._wait_for_workers(workers_range)
        flags = self._shm_done_flags
        idx = self._worker_indices
        workers_range = list(workers_range)
        t_start = time.monotonic()
        timeout = self.BATCHED_PIPE_TIMEOUT
        first_nap = min(FIRST_NAP_FRACTION * self._last_wait_s, MAX_FIRST_NAP_S)
        polls = 0
        spin_until = None
        while True:
            if all(flags[idx[i]] for i in workers_range):
                for i in workers_range:
                    flags[idx[i]] = 0
                self._last_wait_s = time.monotonic() - t_start
                return
            polls += 1
            now = time.monotonic()
            if polls == 1 and first_nap > 0.0:
                time.sleep(first_nap)
                continue
            if spin_until is None:
                spin_until = now + PARENT_SPIN_S
            if now < spin_until:
                os.sched_yield()
            else:
                time.sleep(POLL_SLEEP_S)
            if (polls & 0x3FF) == 0:
                if now - t_start > timeout:
                    raise RuntimeError(f"Failed to run all workers within the {timeout} sec time limit "
                                       "(BATCHED_PIPE_TIMEOUT)")
                for i in workers_range:
                    if not flags[idx[i]] and not self._workers[i].is_alive():
                        try:
                            self._shutdown_workers()
                        finally:
                            raise RuntimeError(f"Cannot proceed, worker {i} dead.")


def make_parallel_env(num_workers: int = 2, settings="prop", seed: Optional[int] = None, keys=None,
                      mp_start_method: str = "fork", worker_spin_s: float = WORKER_SPIN_S,
                      **env_kwargs) -> PoliteParallelEnv:
    """``num_workers`` processes, each with ``make_env(settings, keys=keys, **env_kwargs)``; worker i
    is seeded ``seed + i`` when ``seed`` is given. ``set_reset_ranges`` and the other env methods are
    called on every worker (``penv.set_reset_ranges(r)``; start the env first, e.g. with a reset)."""
    if not (isinstance(num_workers, int) and num_workers >= 1):
        raise ValueError(f"num_workers must be an int >= 1, got {num_workers!r}")
    fns = [functools.partial(make_env, settings, seed=None if seed is None else seed + i, keys=keys,
                             **env_kwargs) for i in range(num_workers)]
    return PoliteParallelEnv(num_workers, fns, mp_start_method=mp_start_method, worker_spin_s=worker_spin_s)
