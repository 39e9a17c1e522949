"""``make_parallel_env``: a TorchRL ParallelEnv of transformed Whipple envs that does not spin.

TorchRL 0.15's ParallelEnv (shared-memory buffers) waits for its workers by spin-polling shared
flags, so the parent process burns a whole core while the workers simulate. On a machine with as
many cores as workers that halves what the workers get. ``PoliteParallelEnv`` waits the same way
but sleeps between polls: first for most of the time the previous wait took, then in short naps.
"""
from __future__ import annotations

import functools
import time
from typing import Optional

from torchrl.envs import ParallelEnv

from .factory import make_env

#: seconds between polls of the workers' done flags after the first, long nap
POLL_SLEEP_S = 5e-5
#: the first nap lasts this fraction of the previous wait (capped at MAX_FIRST_NAP_S)
FIRST_NAP_FRACTION = 0.8
MAX_FIRST_NAP_S = 0.02


class PoliteParallelEnv(ParallelEnv):
    """ParallelEnv whose parent sleeps between polls instead of spinning: a first nap of 80 % of the
    previous wait, then naps of POLL_SLEEP_S."""

    _last_wait_s = 0.0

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
                      mp_start_method: str = "fork", **env_kwargs) -> PoliteParallelEnv:
    """``num_workers`` processes, each with ``make_env(settings, keys=keys, **env_kwargs)``; worker i
    is seeded ``seed + i`` when ``seed`` is given. ``set_reset_ranges`` and the other env methods are
    called on every worker (``penv.set_reset_ranges(r)``; start the env first, e.g. with a reset)."""
    if not (isinstance(num_workers, int) and num_workers >= 1):
        raise ValueError(f"num_workers must be an int >= 1, got {num_workers!r}")
    fns = [functools.partial(make_env, settings, seed=None if seed is None else seed + i, keys=keys,
                             **env_kwargs) for i in range(num_workers)]
    return PoliteParallelEnv(num_workers, fns, mp_start_method=mp_start_method)
