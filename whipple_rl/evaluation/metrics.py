"""Metrics arithmetic of the paper's evaluation (section 5.3), on plain numbers.

- per ride: the distance t0 = d(P, P_P0) (rear wheel contact point to the nearest path point, m) is
  sampled once per control step; ``mean_distance`` (paper: t0-bar_k(v)) is its mean over the ride,
  ``max_distance`` (t0-hat_k(v)) its maximum;
- over agents: ``T(v) = 1/N sum_k t0-bar_k(v)``, with the speed marked failed when any agent fails.
"""
from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import asdict, dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

#: failure thresholds (paper section 3.3): distance eta_y (m) and roll angle eta_phi (rad)
DISTANCE_THRESHOLD = 3.5
ROLL_THRESHOLD = float(np.radians(45.0))


def distance_metrics(distances: Sequence[float] | np.ndarray) -> tuple[float, float]:
    """``(mean, max)`` of the distances t0 (m) sampled over a ride; ``ValueError`` if empty or not finite."""
    d = np.asarray(distances, dtype=float).ravel()
    if d.size == 0:
        raise ValueError("distances must contain at least one sample")
    if not np.all(np.isfinite(d)):
        raise ValueError("distances must be finite")
    if np.any(d < 0):
        raise ValueError("distances must be >= 0")
    return float(d.mean()), float(d.max())


@dataclass(frozen=True)
class SegmentMetrics:
    """Distances of one ride within one segment of its path (a named group of path elements).

    samples: control-step samples whose P_P0 lies on the segment; time_share: their share of the
    ride's samples; mean_distance, max_distance: of t0 over those samples (m; NaN when none);
    distance_share: the segment's share of the sum of t0 over the ride (how much of the ride's mean
    distance it makes; its time share when every distance is 0).
    """

    segment: str
    samples: int
    time_share: float
    mean_distance: float
    max_distance: float
    distance_share: float

    def as_dict(self) -> dict:
        return asdict(self)


def segment_metrics(distances: Sequence[float] | np.ndarray, element_index: Sequence[int] | np.ndarray,
                    segments: Mapping[str, Sequence[int]], rest: str | None = "other") -> list[SegmentMetrics]:
    """Per-segment mean and max of the distances t0 (m) of one ride.

    ``element_index[i]``: index of the path element holding P_P0 at sample ``i``; ``segments``: name ->
    element indices (e.g. ``whipple_rl.paths.BENCHMARK_SEGMENTS``; an element may belong to one
    segment only). ``rest``: name of a last row for the samples on no segment (``None``: no such row).
    Rows in the order of ``segments``; the time and distance shares over all rows sum to 1.
    """
    d = np.asarray(distances, dtype=float).ravel()
    idx = np.asarray(element_index).ravel()
    if d.shape != idx.shape:
        raise ValueError(f"distances and element_index must have the same length, got {d.size} and {idx.size}")
    distance_metrics(d)   # the same checks: non-empty, finite, >= 0
    if not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"element_index must hold integers, got dtype {idx.dtype}")
    seen: dict[int, str] = {}
    for name, members in segments.items():
        for k in members:
            if int(k) in seen:
                raise ValueError(f"element {int(k)} is in two segments: {seen[int(k)]!r} and {name!r}")
            seen[int(k)] = name
    if rest is not None and rest in segments:
        raise ValueError(f"rest name {rest!r} is also a segment name")
    total = float(d.sum())
    groups = [(name, np.isin(idx, np.asarray(list(members), dtype=np.int64))) for name, members in segments.items()]
    if rest is not None:
        covered = np.zeros(idx.shape, dtype=bool)
        for _, mask in groups:
            covered |= mask
        groups.append((rest, ~covered))
    rows = []
    for name, mask in groups:
        n = int(mask.sum())
        dm = d[mask]
        rows.append(SegmentMetrics(
            segment=str(name), samples=n, time_share=n / d.size,
            mean_distance=float(dm.mean()) if n else math.nan, max_distance=float(dm.max()) if n else math.nan,
            distance_share=float(dm.sum()) / total if total > 0 else (n / d.size)))
    return rows


def failure_reason(roll: float, distance: float, solver_ok: bool = True, solver_message: str = "",
                   roll_threshold: float = ROLL_THRESHOLD,
                   distance_threshold: float = DISTANCE_THRESHOLD) -> str:
    """Why a ride fails at this sample: ``""`` (no failure), ``"roll"``, ``"distance"`` or ``"solver: ..."``.

    ``roll`` in rad, ``distance`` in m. The roll test comes first: a falling bicycle usually also
    leaves the path.
    """
    if not solver_ok:
        return "solver: " + (solver_message or "simulation step failed")
    if not np.isfinite(roll) or abs(roll) > roll_threshold:
        return "roll"
    if not np.isfinite(distance) or distance > distance_threshold:
        return "distance"
    return ""


@dataclass(frozen=True)
class SpeedAggregate:
    """T(v) over agents at one (path kind, speed)."""

    path: str
    speed: float
    T: float                 # mean over agents of mean_distance (m)
    max_distance: float      # max over agents of max_distance (m)
    n_agents: int
    n_failed: int

    @property
    def failed(self) -> bool:
        return self.n_failed > 0

    def as_dict(self) -> dict:
        return {"path": self.path, "speed": self.speed, "T": self.T, "max_distance": self.max_distance,
                "n_agents": self.n_agents, "n_failed": self.n_failed, "failed": self.failed}


def aggregate_T(rows: Iterable[Mapping], policies: Sequence[str] | None = None) -> list[SpeedAggregate]:
    """T(v) per (path, speed) from result rows ``{"path", "speed", "policy", "mean_distance", "max_distance", "failed"}``.

    ``policies``: restrict to these agents (all by default). Several rows of one agent at one
    (path, speed) (e.g. several random paths) are first averaged per agent, so that every agent
    weighs the same. Sorted by path, then speed.
    """
    per_agent: dict[tuple[str, float, str], list[Mapping]] = defaultdict(list)
    for row in rows:
        if policies is not None and row["policy"] not in policies:
            continue
        per_agent[(str(row["path"]), float(row["speed"]), str(row["policy"]))].append(row)
    groups: dict[tuple[str, float], list[tuple[float, float, bool]]] = defaultdict(list)
    for (path, speed, _policy), agent_rows in per_agent.items():
        mean_d = float(np.mean([float(r["mean_distance"]) for r in agent_rows]))
        max_d = float(np.max([float(r["max_distance"]) for r in agent_rows]))
        failed = any(bool(r["failed"]) for r in agent_rows)
        groups[(path, speed)].append((mean_d, max_d, failed))
    out = []
    for (path, speed), values in sorted(groups.items()):
        means, maxes, fails = zip(*values)
        out.append(SpeedAggregate(path=path, speed=speed, T=float(np.mean(means)), max_distance=float(np.max(maxes)),
                                  n_agents=len(values), n_failed=int(sum(fails))))
    return out


def policy_summary(rows: Iterable[Mapping]) -> list[dict]:
    """Per (policy, path): the worst speed's mean and max distance, and the number of failed rides."""
    groups: dict[tuple[str, str], list[Mapping]] = defaultdict(list)
    for row in rows:
        groups[(str(row["policy"]), str(row["path"]))].append(row)
    out = []
    for (policy, path), rs in sorted(groups.items()):
        means = [float(r["mean_distance"]) for r in rs]
        maxes = [float(r["max_distance"]) for r in rs]
        i_mean, i_max = int(np.argmax(means)), int(np.argmax(maxes))
        out.append({
            "policy": policy, "path": path, "rides": len(rs),
            "failed_rides": int(sum(bool(r["failed"]) for r in rs)),
            "max_mean_distance": means[i_mean], "speed_of_max_mean_distance": float(rs[i_mean]["speed"]),
            "max_max_distance": maxes[i_max], "speed_of_max_max_distance": float(rs[i_max]["speed"]),
        })
    return out


def parse_speeds(text: str | Sequence[float]) -> list[float]:
    """Speeds in m/s from ``"a:b:step"`` (inclusive range), ``"v1,v2,..."`` or a sequence.

    Every speed must lie in (0, 10] m/s; ``ValueError`` names the bad entry otherwise.
    """
    if isinstance(text, str):
        spec = text.strip()
        if not spec:
            raise ValueError("speeds: empty speed list; expected 'a:b:step' or 'v1,v2,...' in m/s")
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError(f"speeds: malformed range {text!r}; expected 'start:stop:step', e.g. '2:7:0.25'")
            try:
                start, stop, step = (float(p) for p in parts)
            except ValueError:
                raise ValueError(f"speeds: malformed range {text!r}; start, stop and step must be numbers") from None
            if not (np.isfinite(step) and step > 0):
                raise ValueError(f"speeds: step must be > 0 in {text!r}")
            if stop < start:
                raise ValueError(f"speeds: stop < start in {text!r}")
            n = int(np.floor((stop - start) / step + 1e-9)) + 1
            if n > 10000:
                raise ValueError(f"speeds: {text!r} gives {n} speeds; at most 10000")
            speeds = [round(start + i * step, 10) for i in range(n)]
        else:
            speeds = []
            for item in spec.split(","):
                item = item.strip()
                try:
                    speeds.append(float(item))
                except ValueError:
                    raise ValueError(f"speeds: malformed entry {item!r} in {text!r}; expected numbers in m/s") from None
    else:
        try:
            speeds = [float(v) for v in text]
        except (TypeError, ValueError):
            raise ValueError(f"speeds: expected numbers in m/s, got {text!r}") from None
        if not speeds:
            raise ValueError("speeds: empty speed list")
    for v in speeds:
        check_speed(v)
    return speeds


def check_speed(speed: float) -> float:
    """``speed`` (m/s) if it lies in (0, 10], else ``ValueError``."""
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise ValueError(f"speed must be a number in (0, 10] m/s, got {speed!r}") from None
    if not (np.isfinite(v) and 0.0 < v <= 10.0):
        raise ValueError(f"speed must lie in (0, 10] m/s, got {speed!r}")
    return v


DEFAULT_SPEEDS = tuple(parse_speeds("2:7:0.25"))
