"""The paper's evaluation figures (matplotlib, Agg backend, PNG files).

- :func:`plot_T_over_speed`: T(v) over speed per policy, failures marked (paper fig. 9 top, middle);
- :func:`plot_distances_over_speed`: mean and max distance over speed for one agent (fig. 9 bottom);
- :func:`plot_ride_over_arclength`: roll, steer and negated path curvature over the first 200 m (fig. 10);
- :func:`plot_trajectory`: the trajectory of P over the path with preview points (fig. 11);
- :func:`plot_training`: validation error and curriculum part over training steps of a run (fig. 8).

Each function writes one PNG and returns its path.
"""
from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    _plt().close(fig)
    return out


def _short(label: str, width: int = 40) -> str:
    label = str(label)
    return label if len(label) <= width else "..." + label[-(width - 3):]


def plot_T_over_speed(rows: Iterable[Mapping], out: str | Path, path_kind: str | None = None,
                      groups: Mapping[str, Sequence[str]] | None = None, title: str | None = None) -> Path:
    """T(v) over speed, one curve per policy (or per group of agents), failures marked.

    rows: result rows ``{"path", "speed", "policy", "mean_distance", "max_distance", "failed"}``.
    path_kind: keep only rows of this path kind ("benchmark", "random"); all when None.
    groups: label -> policies whose rides are averaged into T(v) (default: each policy alone).
    A speed where any agent of a curve failed is drawn as a hollow, translucent marker joined by a
    dotted line (as in the paper's fig. 9).
    """
    from whipple_rl.evaluation.metrics import aggregate_T

    plt = _plt()
    rows = [r for r in rows if path_kind is None or r["path"] == path_kind]
    if groups is None:
        policies = sorted({str(r["policy"]) for r in rows}, key=lambda p: [str(r["policy"]) for r in rows].index(p))
        groups = {p: [p] for p in policies}
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (label, members) in enumerate(groups.items()):
        agg = aggregate_T(rows, policies=list(members))
        if not agg:
            continue
        color = f"C{i % 10}"
        v = np.array([a.speed for a in agg])
        T = np.array([a.T for a in agg])
        failed = np.array([a.failed for a in agg])
        ax.plot(v, T, color=color, lw=1.2, ls="-", label=_short(label))
        for k in range(len(v) - 1):   # dotted where a failed speed is involved
            if failed[k] or failed[k + 1]:
                ax.plot(v[k:k + 2], T[k:k + 2], color="white", lw=1.6)
                ax.plot(v[k:k + 2], T[k:k + 2], color=color, lw=1.2, ls=":")
        ax.scatter(v[~failed], T[~failed], color=color, s=22, zorder=3)
        if failed.any():
            ax.scatter(v[failed], T[failed], facecolors="none", edgecolors=color, alpha=0.5, s=40, zorder=3,
                       label=f"{_short(label, 25)}: failed")
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("T(v) = mean distance d(P, P_P0) (m)")
    ax.set_title(title or f"T(v) on {path_kind or 'all'} paths")
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return _save(fig, out)


def plot_distances_over_speed(rows: Iterable[Mapping], out: str | Path, policy: str | None = None,
                              path_kind: str = "benchmark", title: str | None = None) -> Path:
    """Mean and max distance d(P, P_P0) over speed for one agent on one path kind (failures marked x)."""
    plt = _plt()
    rows = [r for r in rows if r["path"] == path_kind and (policy is None or r["policy"] == policy)]
    if policy is None and rows:
        policy = rows[0]["policy"]
        rows = [r for r in rows if r["policy"] == policy]
    by_speed: dict[float, list[Mapping]] = defaultdict(list)
    for r in rows:
        by_speed[float(r["speed"])].append(r)
    v = np.array(sorted(by_speed))
    mean_d = np.array([np.mean([float(r["mean_distance"]) for r in by_speed[s]]) for s in v])
    max_d = np.array([np.max([float(r["max_distance"]) for r in by_speed[s]]) for s in v])
    failed = np.array([any(bool(r["failed"]) for r in by_speed[s]) for s in v], dtype=bool)
    fig, ax = plt.subplots(figsize=(7, 4))
    if len(v):
        ax.plot(v, max_d, "o-", color="C3", ms=4, label="max distance")
        ax.plot(v, mean_d, "s-", color="C0", ms=4, label="mean distance")
        if failed.any():
            ax.plot(v[failed], max_d[failed], "x", color="k", ms=9, mew=2, label="failed")
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("distance d(P, P_P0) (m)")
    ax.set_title(title or f"{_short(policy or '')} on the {path_kind} path")
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    return _save(fig, out)


def plot_segments_over_speed(rows: Iterable[Mapping], out: str | Path, policy: str | None = None,
                             title: str | None = None) -> Path:
    """Mean distance (m) per benchmark-path segment over speed (m/s) for one policy: the ``"segments"``
    of its benchmark rows (``sweeps.run_job``), with the whole lap's mean as a dashed black line;
    failed rides are marked x on the lap's line. ``ValueError`` when no row has segments."""
    plt = _plt()
    rows = [r for r in rows if r.get("path") == "benchmark" and r.get("segments")
            and (policy is None or r["policy"] == policy)]
    if not rows:
        raise ValueError("no benchmark rows with per-segment distances" + (f" for policy {policy!r}" if policy else ""))
    if policy is None:
        policy = str(rows[0]["policy"])
        rows = [r for r in rows if r["policy"] == policy]
    rows = sorted(rows, key=lambda r: float(r["speed"]))
    v = np.array([float(r["speed"]) for r in rows])
    names = list(dict.fromkeys(name for r in rows for name in r["segments"]))
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for j, name in enumerate(names):
        y = [r["segments"].get(name, {}).get("mean_distance") for r in rows]
        y = np.array([np.nan if val is None else float(val) for val in y])
        ax.plot(v, y, "o-", ms=3, color=f"C{(j + 1) % 10}", label=name)
    lap = np.array([float(r["mean_distance"]) for r in rows])
    ax.plot(v, lap, "--", color="k", lw=1.5, label="whole lap")
    failed = np.array([bool(r["failed"]) for r in rows])
    if failed.any():
        ax.plot(v[failed], lap[failed], "x", color="k", ms=9, mew=2, label="failed")
    ax.set_xlabel("forward speed v (m/s)")
    ax.set_ylabel("mean distance t0 (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    ax.set_title(title or f"{_short(policy)}: mean distance per segment of the benchmark path")
    return _save(fig, out)


def plot_ride_over_arclength(result, out: str | Path, s_max: float = 200.0, title: str | None = None) -> Path:
    """Roll and steer angle (deg) of one ride and the negated path curvature (1/m) over arc length s (m)."""
    plt = _plt()
    s = np.asarray(result.s, dtype=float)
    keep = s <= s_max
    s_k = s[keep]
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    axes[0].plot(s_k, np.degrees(result.roll[keep]), color="C0")
    axes[0].set_ylabel("roll (deg)")
    axes[1].plot(s_k, np.degrees(result.steer[keep]), color="C1")
    axes[1].set_ylabel("steer (deg)")
    if result.path is not None:
        top = min(s_max, float(result.path.length)) if not result.path.closed else s_max
        grid = np.linspace(0.0, max(top, 1e-6), 2000)
        curv = np.array([result.path.curvature(g % result.path.length if result.path.closed else g) for g in grid])
        axes[2].plot(grid, -curv, color="C2")
    axes[2].set_ylabel("-curvature (1/m)")
    axes[2].set_xlabel("arc length s of P_P0 (m)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title or f"{_short(result.policy)}, {result.path_name} path, {result.speed:g} m/s")
    return _save(fig, out)


def plot_distance_by_segment(result, out: str | Path, title: str | None = None) -> Path:
    """Where a ride's distance comes from: t0 = d(P, P_P0) (m) over the arc length s of P_P0 (m) with
    the path's segments shaded (``RideResult.default_segments``), and per segment its mean (bar) and max (dot)
    distance, labelled with its share of the ride's summed distance."""
    plt = _plt()
    segments, rest = result.default_segments()
    rows = result.segment_metrics(segments, rest=rest)
    path = result.path
    starts = np.asarray(path.element_starts, dtype=float)
    lengths = np.array([e.arc_length for e in path.elements], dtype=float)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(9, 6.5), gridspec_kw={"height_ratios": [1.3, 1.0]})
    s = np.asarray(result.s, dtype=float)
    s_path = s % path.length if path.closed else s
    colours = {name: f"C{(j + 1) % 10}" for j, name in enumerate(segments)}
    for name, members in segments.items():
        for j, k in enumerate(sorted(members)):
            ax0.axvspan(starts[k], starts[k] + lengths[k], color=colours[name], alpha=0.18, lw=0,
                        label=name if j == 0 else None)
    t0 = np.asarray(result.t0, dtype=float)
    jumps = np.flatnonzero(np.abs(np.diff(s_path)) > 0.5 * float(path.length)) + 1   # P_P0 passed the start
    ax0.plot(np.insert(s_path, jumps, np.nan), np.insert(t0, jumps, np.nan), color="k", lw=1.0, label="t0")
    ax0.set_xlim(0.0, float(path.length) if path.closed else max(float(s_path.max()), 1e-6))
    ax0.set_xlabel("arc length s of P_P0 (m)")
    ax0.set_ylabel("distance t0 (m)")
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=7, ncol=4, loc="upper left")
    names = [r.segment for r in rows]
    y = np.arange(len(rows))
    means = np.array([r.mean_distance for r in rows], dtype=float)
    maxes = np.array([r.max_distance for r in rows], dtype=float)
    ax1.barh(y, np.nan_to_num(means), color=[colours.get(n, "0.6") for n in names], alpha=0.8, label="mean")
    ax1.plot(maxes, y, "o", color="k", ms=4, label="max")
    for yi, r in zip(y, rows):
        if r.samples:
            ax1.annotate(f"{100 * r.distance_share:.0f} % of sum, {100 * r.time_share:.0f} % of time",
                         (r.max_distance, yi), textcoords="offset points", xytext=(6, -3), fontsize=7)
    ax1.set_yticks(y, names)
    ax1.invert_yaxis()
    ax1.set_xlabel("distance t0 (m)")
    ax1.grid(alpha=0.3, axis="x")
    ax1.legend(fontsize=7, loc="lower right")
    ax1.set_xlim(0.0, 1.35 * float(np.nanmax(maxes)) if np.any(np.isfinite(maxes)) and np.nanmax(maxes) > 0 else 1.0)
    ax0.set_title(title or f"{_short(result.policy)}, {result.path_name} path, {result.speed:g} m/s: "
                           f"mean {result.mean_distance:.3f} m, max {result.max_distance:.3f} m")
    fig.tight_layout()
    return _save(fig, out)


def plot_trajectory(result, out: str | Path, n_frames: int = 6, title: str | None = None) -> Path:
    """The path, the trajectory of P and, at ``n_frames`` times, the preview points P_P0 .. P_P4."""
    from whipple_rl.paths import plot_path

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 7))
    if result.path is not None:
        plot_path(result.path, ax=ax)
    ax.plot(result.P[:, 0], result.P[:, 1], color="C3", lw=1.0, label="P (rear contact)")
    if result.path is not None and n_frames > 0 and len(result.t) > 1:
        idx = np.unique(np.linspace(0, len(result.t) - 1, n_frames + 2).astype(int)[1:-1])
        for j, i in enumerate(idx):
            pts = result.preview_points(int(i))
            ax.plot(pts[:, 0], pts[:, 1], "o", ms=5, mfc="none", color="C4",
                    label="preview points P_P0..P_P4" if j == 0 else None)
            ax.plot(*result.P[i], "o", color="C3", ms=4)
            ax.annotate(chr(ord("a") + j), result.P[i], textcoords="offset points", xytext=(5, 5), fontsize=9)
    if result.failed:
        ax.plot(*result.P[-1], "x", color="k", ms=10, mew=2, label=f"failed ({result.failure_reason})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or f"{_short(result.policy)}, {result.path_name} path, {result.speed:g} m/s: "
                          f"mean {result.mean_distance:.3f} m, max {result.max_distance:.3f} m")
    return _save(fig, out)


def read_training_log(run_dir: str | Path) -> dict[str, np.ndarray]:
    """Validation error and curriculum part over training steps from a run folder.

    Reads ``summary.json``'s ``"validations"`` list (``{"step", "part", "mean_error", ...}``, written
    by ``whipple-rl train``); falls back to the CSV logs ``logs/train/scalars/validation/mean_error.csv``
    and ``logs/train/scalars/curriculum/part.csv`` (lines ``step,value``). Returns arrays ``step``,
    ``validation_error``, ``part`` (one entry per validation).
    """
    run_dir = Path(run_dir)
    summary = run_dir / "summary.json"
    if summary.is_file():
        vals = json.loads(summary.read_text()).get("validations") or []
        if vals:
            def col(*names):
                out = []
                for v in vals:
                    value = next((v[n] for n in names if v.get(n) is not None), math.nan)
                    out.append(float(value))
                return np.array(out, dtype=float)

            return {"step": col("step", "steps"), "validation_error": col("mean_error", "validation_error"),
                    "part": col("part", "curriculum_part")}
    scalars = run_dir / "logs" / "train" / "scalars"
    err_csv, part_csv = scalars / "validation" / "mean_error.csv", scalars / "curriculum" / "part.csv"
    if err_csv.is_file():
        def read(p: Path) -> np.ndarray:
            with p.open(newline="") as fh:
                rows = [r for r in csv.reader(fh) if len(r) >= 2]
            return np.array([[float(r[0]), float(r[1])] for r in rows], dtype=float).reshape(-1, 2)

        err = read(err_csv)
        part = read(part_csv) if part_csv.is_file() else np.empty((0, 2))
        if part.size:  # the part logged at (or last before) each validation step
            idx = np.searchsorted(part[:, 0], err[:, 0], side="right") - 1
            parts = np.where(idx >= 0, part[np.clip(idx, 0, None), 1], np.nan)
        else:
            parts = np.full(len(err), np.nan)
        return {"step": err[:, 0], "validation_error": err[:, 1], "part": parts}
    raise FileNotFoundError(f"{str(run_dir)!r}: no validations in summary.json and no "
                            f"logs/train/scalars/validation/mean_error.csv")


def plot_training(run_dir: str | Path, out: str | Path, sma: int = 20, title: str | None = None) -> Path:
    """Validation error (raw and simple moving average over ``sma`` validations) and curriculum part over steps."""
    plt = _plt()
    log = read_training_log(run_dir)
    step, err, part = log["step"], log["validation_error"], log["part"]
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax0.plot(step, err, color="C0", alpha=0.35, lw=0.8, label="validation error e")
    if len(err) >= 2 and sma > 1:
        k = min(sma, len(err))
        smooth = np.convolve(err, np.ones(k) / k, mode="valid")
        ax0.plot(step[k - 1:], smooth, color="C0", lw=1.6, label=f"SMA k={k}")
    ax0.axhline(0.2 / 3.5, color="k", ls="--", lw=0.8, label="eta_e = 0.2 m / 3.5 m")
    ax0.set_ylabel("validation error e")
    ax0.set_ylim(0, 1)
    ax0.grid(alpha=0.3)
    ax0.legend(fontsize=8)
    ax1.step(step, part, where="post", color="C1")
    ax1.set_ylabel("curriculum part")
    ax1.set_xlabel("training steps")
    ax1.set_yticks([1, 2, 3, 4])
    ax1.grid(alpha=0.3)
    ax0.set_title(title or f"training of {Path(run_dir).name}")
    return _save(fig, out)
