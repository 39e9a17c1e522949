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


def draw_benchmark_figure(out="docs/img/benchmark_path.png", dpi: int = 110):
    """Draw the benchmark path with its element indices and named segments to ``out`` (PNG).

    Regenerate with ``python -m whipple_rl.paths.plotting``.
    """
    import pathlib

    from matplotlib.figure import Figure

    from .benchmark import BENCHMARK_SEGMENTS, benchmark_path

    path = benchmark_path()
    fig = Figure(figsize=(10, 5.2))
    ax = fig.subplots()
    plot_path(path, ax=ax, label="benchmark path", annotate=True, color="0.55", lw=1.2)
    colors = ["C3", "C4", "C5", "C6", "C1", "C2", "C9", "C8"]
    for j, (name, idx) in enumerate(BENCHMARK_SEGMENTS.items()):
        for n, i in enumerate(idx):
            s0 = path.element_starts[i]
            s = np.linspace(s0, s0 + path.elements[i].arc_length, 200)
            xy = path.position(s)
            ax.plot(xy[:, 0], xy[:, 1], color=colors[j % len(colors)], lw=2.2,
                    label=name.replace("_", " ") if n == 0 else None)
    ax.set_title(f"benchmark path: {len(path.elements)} elements, {path.length:.1f} m, closed "
                 "(start (0, 0), heading +x, counter-clockwise)", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=5, frameon=False)
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    return out


if __name__ == "__main__":  # pragma: no cover
    print(draw_benchmark_figure())
