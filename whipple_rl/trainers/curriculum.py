"""Curriculum (paper 4.3, Table 5, fig. 7) and validation arithmetic (paper 4.2).

The curriculum is a small callable object, independent of the learner, so that it can be tested with a
fake validator. Steps are *learning steps* = environment steps summed over all workers.

* Four parts (Table 5). After a fully successful validation in part k < 4 the reset ranges widen
  linearly from part k to part k + 1 over ``n_dec`` steps; no validation is done while widening.
* A fully successful validation in part 4 ends the curriculum; training may continue with the
  part-4 ranges.
* A validation is due after a window of ``n_max`` consecutive steps without failure (in one worker)
  has been seen since the last validation, and at least ``min_gap`` steps after the last validation.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

#: distance threshold eta_y (m): a ride fails beyond it
ETA_Y = 3.5
#: error threshold eta_e = 0.2 m / eta_y: a ride succeeds when e_i <= eta_e
ETA_E = 0.2 / ETA_Y
N_PARTS = 4


def ride_error(distances: Sequence[float], failed: bool, eta_y: float = ETA_Y,
               ignore_fraction: float = 0.2) -> float:
    """Normalised error e_i of one validation ride (paper eq. 7).

    distances: t0 (m) at each control step of the ride; failed: a threshold was exceeded.
    Returns 1 on failure, else mean(t0 over the last 80 % of the ride) / eta_y, clipped to [0, 1].
    """
    if failed:
        return 1.0
    d = np.asarray(distances, dtype=float).ravel()
    if d.size == 0:
        raise ValueError("distances must not be empty for a ride that did not fail")
    if not np.all(np.isfinite(d)):
        return 1.0
    start = int(round(ignore_fraction * d.size))
    start = min(start, d.size - 1)
    return float(min(1.0, np.mean(np.abs(d[start:])) / eta_y))


def validation_success(errors: Sequence[float], eta_e: float = ETA_E) -> bool:
    """A validation is fully successful when every ride error e_i <= eta_e."""
    errors = list(errors)
    if not errors:
        raise ValueError("errors must not be empty")
    return all(e <= eta_e + 1e-12 for e in errors)  # tolerance: mean of 0.2 m is 0.2000...04


def _default_ranges() -> tuple[Callable[[int], Any], Callable[[Any, Any, float], Any]]:
    from whipple_rl.envs.ranges import ResetRanges  # late: the env package is heavy

    return ResetRanges.for_part, ResetRanges.lerp


@dataclass
class CurriculumState:
    """Serialisable state of the curriculum (ints / floats / bools only)."""

    part: int = 1                      # current part 1..4 (the target part while widening)
    widen_start: int | None = None     # step at which widening to `part` started, None if not widening
    complete: bool = False
    steps_to_end: int | None = None    # step of the validation that ended the curriculum
    advances: list = field(default_factory=list)  # [step, new_part] per advance


class Curriculum:
    """The four-part curriculum; ``ranges(step)`` gives the reset ranges to use at ``step``.

    for_part(k) -> ranges of part k; lerp(a, b, frac) -> ranges in between. Default: the env's
    ``ResetRanges.for_part`` / ``ResetRanges.lerp``.
    """

    def __init__(self, n_dec: int = 10_000, for_part: Callable[[int], Any] | None = None,
                 lerp: Callable[[Any, Any, float], Any] | None = None,
                 state: CurriculumState | None = None) -> None:
        if n_dec < 0:
            raise ValueError(f"n_dec must be >= 0, got {n_dec}")
        if for_part is None or lerp is None:
            dp, dl = _default_ranges()
            for_part, lerp = for_part or dp, lerp or dl
        self.n_dec = int(n_dec)
        self._for_part, self._lerp = for_part, lerp
        self.state = state or CurriculumState()

    # -- queries -------------------------------------------------------------------------------
    @property
    def part(self) -> int:
        return self.state.part

    @property
    def complete(self) -> bool:
        return self.state.complete

    def widening(self, step: int) -> bool:
        """True while the ranges are being widened (no validation then)."""
        s = self.state
        return s.widen_start is not None and step - s.widen_start < self.n_dec

    def widen_fraction(self, step: int) -> float:
        """0..1 progress of the widening to the current part (1 when not widening)."""
        s = self.state
        if s.widen_start is None or self.n_dec == 0:
            return 1.0
        return float(min(1.0, max(0.0, (step - s.widen_start) / self.n_dec)))

    def ranges(self, step: int) -> Any:
        """Reset ranges at ``step``: part ranges, or the linear blend while widening."""
        s = self.state
        if self.widening(step):
            return self._lerp(self._for_part(s.part - 1), self._for_part(s.part), self.widen_fraction(step))
        return self._for_part(s.part)

    def ranges_key(self, step: int) -> tuple:
        """A hashable description of ``ranges(step)`` (to detect changes cheaply)."""
        return (self.state.part, round(self.widen_fraction(step), 6) if self.widening(step) else 1.0)

    # -- events --------------------------------------------------------------------------------
    def on_validation(self, step: int, success: bool) -> str:
        """Feed the result of a validation at ``step``; returns what happened:
        "none" (failed or after the end), "advance" (widening to the next part started) or "end"."""
        s = self.state
        if self.widening(step):
            raise RuntimeError(f"validation at step {step} while widening (no validation while widening)")
        if s.widen_start is not None:  # widening has finished
            s.widen_start = None
        if not success or s.complete:
            return "none"
        if s.part < N_PARTS:
            s.part += 1
            s.widen_start = int(step)
            s.advances.append([int(step), s.part])
            return "advance"
        s.complete = True
        s.steps_to_end = int(step)
        return "end"

    def state_dict(self) -> dict:
        return asdict(self.state)

    def load_state_dict(self, d: dict) -> None:
        self.state = CurriculumState(**d)


@dataclass
class ValidationSchedule:
    """When to validate (paper 4.2): after a failure-free window of ``n_max`` steps in one worker,
    at least ``min_gap`` steps after the previous validation, and never while widening.

    ``observe(failed)`` takes the failure flags of a batch, shape [workers, time] (bool), in time order.
    """

    n_workers: int
    n_max: int = 1200
    min_gap: int = 4000
    last_validation: int | None = None
    window_seen: bool = False
    clean: list = field(default_factory=list)   # failure-free steps so far, per worker

    def __post_init__(self) -> None:
        if not self.clean:
            self.clean = [0] * self.n_workers

    def observe(self, failed: np.ndarray) -> None:
        failed = np.asarray(failed, dtype=bool).reshape(self.n_workers, -1)
        for w in range(self.n_workers):
            row = failed[w]
            idx = np.flatnonzero(row)
            if idx.size == 0:
                self.clean[w] += row.size
            else:
                # longest clean run inside the batch (incl. the run carried in) reaching n_max?
                runs = np.diff(np.concatenate(([-1], idx))) - 1
                runs[0] += self.clean[w]
                if runs.max() >= self.n_max:
                    self.window_seen = True
                self.clean[w] = int(row.size - 1 - idx[-1])
            if self.clean[w] >= self.n_max:
                self.window_seen = True

    def observe_run(self, longest_clean_run: int) -> None:
        """Alternative to ``observe``: the longest failure-free run (steps) seen so far in any one
        trajectory that is still going or ended without failure."""
        if longest_clean_run >= self.n_max:
            self.window_seen = True

    def due(self, step: int, widening: bool) -> bool:
        if widening or not self.window_seen:
            return False
        return self.last_validation is None or step - self.last_validation >= self.min_gap

    def validated(self, step: int) -> None:
        """Record a validation at ``step``: a new failure-free window is needed for the next one."""
        self.last_validation = int(step)
        self.window_seen = False
        self.clean = [0] * self.n_workers

    def state_dict(self) -> dict:
        return asdict(self)

    def load_state_dict(self, d: dict) -> None:
        for k, v in d.items():
            setattr(self, k, v)
        if len(self.clean) != self.n_workers:
            self.clean = [0] * self.n_workers
