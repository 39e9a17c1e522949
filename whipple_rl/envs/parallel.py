"""``make_parallel_env``: a TorchRL ``ParallelEnv`` of transformed Whipple envs, one per worker process."""
from __future__ import annotations

import functools
from typing import Optional

from torchrl.envs import ParallelEnv

from .factory import make_env


def make_parallel_env(num_workers: int = 2, settings="prop", seed: Optional[int] = None, keys=None,
                      mp_start_method: str = "fork", **env_kwargs) -> ParallelEnv:
    """``num_workers`` processes, each with ``make_env(settings, keys=keys, **env_kwargs)``; worker i
    is seeded ``seed + i`` when ``seed`` is given. ``set_reset_ranges`` and the other env methods are
    called on every worker (``penv.set_reset_ranges(r)``; start the env first, e.g. with a reset).

    TorchRL's ParallelEnv waits for its workers by polling, so its parent process keeps a core busy:
    it pays off only with more cores than workers. The ``fast`` training preset collects with TorchRL's
    ``MultiAsyncCollector`` instead (``whipple_rl.trainers.presets``)."""
    if not (isinstance(num_workers, int) and num_workers >= 1):
        raise ValueError(f"num_workers must be an int >= 1, got {num_workers!r}")
    fns = [functools.partial(make_env, settings, seed=None if seed is None else seed + i, keys=keys,
                             **env_kwargs) for i in range(num_workers)]
    return ParallelEnv(num_workers, fns, mp_start_method=mp_start_method)
