"""Choosing one agent among several candidates (e.g. the snapshots of ``train --keep-validated``).

Every candidate rides the same rides (``sweeps.sweep``); candidates are ranked by, in this order:
the number of failed rides, the worst mean distance over the rides (m), the worst max distance (m).
The default rides are random paths of curriculum part 4 with a path seed (1000) that the results
page's evaluation (seed 0) does not use, so that the benchmark path and the evaluation's random paths
stay untouched by the choice.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

#: path seed of the selection rides (the results page evaluates with seed 0)
SELECTION_SEED = 1000
SELECTION_SPEEDS = "2:7:0.5"


@dataclass(frozen=True)
class CandidateScore:
    """One candidate's rides summarised. Distances in m."""

    policy: str
    rides: int
    failures: int
    worst_mean_distance: float
    worst_max_distance: float
    mean_of_mean_distances: float

    def key(self) -> tuple:
        return (self.failures, self.worst_mean_distance, self.worst_max_distance)

    def as_dict(self) -> dict:
        return asdict(self)


def candidate_files(sources: Sequence[str | Path]) -> list[str]:
    """Files from ``sources``: a folder gives its ``*.pt`` files (sorted), a file itself; other policy
    specs (``pretrained``, ``lqr``) pass through. ``ValueError`` when nothing is left."""
    out: list[str] = []
    for src in sources:
        p = Path(src)
        if p.is_dir() and not (p / "checkpoint.pt").exists():
            out += [str(f) for f in sorted(p.glob("*.pt"))]
        else:
            out.append(str(src))
    if not out:
        raise ValueError(f"no candidate policies in {list(map(str, sources))}")
    return out


def score_rows(rows: Sequence[dict]) -> list[CandidateScore]:
    """Scores per policy label from sweep rows, best first."""
    by: dict[str, list[dict]] = {}
    for r in rows:
        by.setdefault(r["policy"], []).append(r)
    scores = []
    for label, rs in by.items():
        means = [float(r["mean_distance"]) for r in rs]
        scores.append(CandidateScore(policy=label, rides=len(rs), failures=sum(bool(r["failed"]) for r in rs),
                                     worst_mean_distance=max(means),
                                     worst_max_distance=max(float(r["max_distance"]) for r in rs),
                                     mean_of_mean_distances=sum(means) / len(means)))
    return sorted(scores, key=CandidateScore.key)


def rank_candidates(candidates: Sequence[str], speeds=SELECTION_SPEEDS, paths=("random",), seed: int = SELECTION_SEED,
                    n_random: int = 1, random_duration: float = 30.0, workers: int | None = None,
                    progress: bool = True, symmetrize: bool = False) -> tuple[list[CandidateScore], list[dict]]:
    """Ride every candidate on the same rides; returns (scores best first, sweep rows).

    symmetrize: ride each candidate's mirror-symmetrised policy (``evaluation.symmetry``), as
    ``whipple-rl export --symmetrize`` would ship it; the labels stay the candidates' specs.
    """
    from whipple_rl.evaluation.metrics import parse_speeds
    from whipple_rl.evaluation.sweeps import parse_path_kinds, rows_without_results, sweep
    from whipple_rl.evaluation.policies import load_policy

    candidates = list(candidates)
    if len(set(candidates)) != len(candidates):
        raise ValueError("candidates must be distinct")
    loaded = [load_policy(spec) for spec in candidates]   # fail on a bad file before any ride
    policies = candidates
    if symmetrize:
        from whipple_rl.evaluation.symmetry import MirrorSymmetricPolicy

        policies = [MirrorSymmetricPolicy(p) for p in loaded]
    rows = sweep(policies, parse_speeds(speeds), parse_path_kinds(paths), labels=candidates, seed=seed,
                 n_random=n_random, workers=workers, progress=progress, random_duration=random_duration)
    rows = rows_without_results(rows)
    return score_rows(rows), rows
