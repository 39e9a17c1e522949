"""Drawing paths with matplotlib (works with the Agg backend: no pyplot window is opened)."""
from __future__ import annotations

import numpy as np

__all__ = ["plot_path"]


def plot_path(path, ax=None, preview_points=None, ds: float = 0.2, joints: bool = True,
              label: str | None = "path", annotate: bool = False, **line_kwargs):
    """Draw ``path`` (x, y in m, equal aspect) on ``ax`` (a new figure if None) and return ``ax``.

    ``preview_points``: optional (k, 2) points (e.g. ``preview_points(path, s0, spacing)``) drawn as
    circles. ``joints``: mark element joints (small dots) and the start (triangle pointing along the
    start tangent). ``annotate``: write each element's index next to its start.
    """
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(7, 7))
        ax = fig.subplots()
    xy = path.sample(ds)
    kw = {"color": "C0", "lw": 1.5}
    kw.update(line_kwargs)
    ax.plot(xy[:, 0], xy[:, 1], label=label, **kw)
    if joints:
        j = path.position(path.element_starts)
        ax.plot(j[:, 0], j[:, 1], ".", color="k", ms=4, label="element joints")
        th = np.degrees(path.start_heading)
        ax.plot([path.start[0]], [path.start[1]], marker=(3, 0, th - 90.0), ms=11, color="C2",
                ls="none", label="start")
    if annotate:
        for i, s0 in enumerate(path.element_starts):
            p = path.position(s0 + 0.5 * path.elements[i].arc_length)
            ax.annotate(str(i), p, fontsize=7, color="0.3", ha="center", va="center",
                        xytext=(0, 7), textcoords="offset points")
    if preview_points is not None:
        pp = np.asarray(preview_points, dtype=float).reshape(-1, 2)
        ax.plot(pp[:, 0], pp[:, 1], "o", mfc="none", color="C3", ms=6, label="preview points")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3)
    return ax
