"""Top-view animation of a ride (GIF via matplotlib's PillowWriter).

The view follows the rear contact point P; drawn are the path, P's trajectory so far, the bicycle
as the segment P-Q and the preview points P_P0 .. P_P4.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def animate_ride(result, out: str | Path, max_frames: int = 300, window: float = 30.0, fps: int | None = None) -> Path:
    """Write a GIF of ``result`` (a RideResult) to ``out``; at most ``max_frames`` frames.

    window: side of the square view around P (m). fps: frames per second (default: real time).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter

    n = len(result.t)
    if n < 2:
        raise ValueError("a ride with at least one control step is needed to animate")
    stride = max(1, int(np.ceil(n / max_frames)))
    frames = list(range(0, n, stride))
    if frames[-1] != n - 1:
        frames.append(n - 1)
    dt = float(result.t[1] - result.t[0]) if n > 1 else 0.05
    if fps is None:
        fps = max(1, int(round(1.0 / (dt * stride))))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)

    fig, ax = plt.subplots(figsize=(5, 5))
    if result.path is not None:
        length = float(result.path.length)
        grid = np.linspace(0.0, length, max(200, int(length * 2)))
        xy = np.array([result.path.position(g) for g in grid])
        ax.plot(xy[:, 0], xy[:, 1], color="0.6", lw=2, zorder=1, label="path")
    (trail,) = ax.plot([], [], color="C3", lw=1.0, zorder=2, label="P")
    (bike,) = ax.plot([], [], color="k", lw=3, solid_capstyle="round", zorder=4)
    (prev,) = ax.plot([], [], "o", ms=6, mfc="none", color="C4", zorder=3, label="preview points")
    text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"{result.path_name} path, {result.speed:g} m/s")
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(out), dpi=80):
        for i in frames:
            P, Q = result.P[i], result.Q[i]
            trail.set_data(result.P[: i + 1, 0], result.P[: i + 1, 1])
            bike.set_data([P[0], Q[0]], [P[1], Q[1]])
            if result.path is not None:
                pts = result.preview_points(i)
                prev.set_data(pts[:, 0], pts[:, 1])
            ax.set_xlim(P[0] - window / 2, P[0] + window / 2)
            ax.set_ylim(P[1] - window / 2, P[1] + window / 2)
            text.set_text(f"t = {result.t[i]:5.1f} s   d = {result.t0[i]:.2f} m\n"
                          f"roll = {np.degrees(result.roll[i]):5.1f} deg   steer = {np.degrees(result.steer[i]):5.1f} deg")
            writer.grab_frame()
    plt.close(fig)
    return out
