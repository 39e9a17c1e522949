"""Curriculum ranges shared with env worker processes through a small memory-mapped file.

Collector worker processes (``MultiSyncCollector`` / ``MultiAsyncCollector``) own their envs, so the
main process cannot call ``env.set_reset_ranges`` on them. Instead the main process writes
(version, part_from, part_to, frac) into a memory-mapped file (only its path is pickled to the
workers, so this works whatever way the collector sends the env factory), and the
``CurriculumSync`` transform of each worker env applies the corresponding ranges before each reset.
"""
from __future__ import annotations

from typing import Any, Callable

import os

import numpy as np
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import Transform


class SharedCurriculum:
    """[version, part_from, part_to, frac] (float64) in a memory-mapped file; picklable by path."""

    def __init__(self, path: str | os.PathLike, create: bool = False) -> None:
        self.path = str(path)
        if create:
            np.zeros(4, dtype=np.float64).tofile(self.path)
        self._mm = None

    def __getstate__(self):
        return {"path": self.path}

    def __setstate__(self, state):
        self.path, self._mm = state["path"], None

    def _map(self) -> np.ndarray:
        if self._mm is None:
            self._mm = np.memmap(self.path, dtype=np.float64, mode="r+", shape=(4,))
        return self._mm

    def publish(self, part_from: int, part_to: int, frac: float) -> None:
        """Workers use lerp(for_part(part_from), for_part(part_to), frac) from their next reset."""
        m = self._map()
        m[1], m[2], m[3] = float(part_from), float(part_to), float(frac)
        m[0] += 1.0
        m.flush()

    def read(self) -> tuple[float, int, int, float]:
        m = self._map()
        return float(m[0]), int(m[1]), int(m[2]), float(m[3])


class CurriculumSync(Transform):
    """Before each reset, set the env's reset ranges from the shared curriculum tensor if it changed."""

    def __init__(self, shared: SharedCurriculum, for_part: Callable[[int], Any] | None = None,
                 lerp: Callable[[Any, Any, float], Any] | None = None) -> None:
        super().__init__()
        self.shared = shared
        self._for_part, self._lerp = for_part, lerp
        self._version = 0.0

    def _ranges_fns(self):
        if self._for_part is None or self._lerp is None:
            from whipple_rl.envs.ranges import ResetRanges

            return ResetRanges.for_part, ResetRanges.lerp
        return self._for_part, self._lerp

    def apply_now(self) -> None:
        version, a, b, frac = self.shared.read()
        if version == self._version or version == 0.0:
            return
        self._version = version
        for_part, lerp = self._ranges_fns()
        ranges = for_part(b) if a == b or frac >= 1.0 else lerp(for_part(a), for_part(b), frac)
        env = self.parent
        while isinstance(env, TransformedEnv):
            env = env.base_env
        env.set_reset_ranges(ranges)

    def _reset_env_preprocess(self, tensordict):
        self.apply_now()
        return tensordict

    def _reset(self, tensordict, tensordict_reset):
        return tensordict_reset
