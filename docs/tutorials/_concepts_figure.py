"""Draws docs/img/concepts_frames.png (the frames, minimal coordinates and preview of docs/concepts.md).

Run from the repository root: ``python docs/tutorials/_concepts_figure.py``. The geometry comes from
the library (path, nearest point, preview, contact points), so the figure shows what the code does.
"""
from __future__ import annotations

import math
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Arc as ArcPatch
from matplotlib.patches import FancyArrowPatch

from whipple_rl.bicycle.kinematics import contact_points
from whipple_rl.paths import Arc, LaneChange, Line, Path, plot_path, preview, preview_points

OUT = FilePath(__file__).resolve().parents[1] / "img" / "concepts_frames.png"


def arrow(ax, p, d, color, label=None, lw=1.6, text_offset=(0.0, 0.0), **kw):
    p, d = np.asarray(p, float), np.asarray(d, float)
    ax.add_patch(FancyArrowPatch(p, p + d, arrowstyle="-|>", mutation_scale=12, color=color, lw=lw, **kw))
    if label:
        ax.text(*(p + 1.08 * d + np.asarray(text_offset)), label, color=color, fontsize=10, ha="center", va="center")


def top_view(ax):
    path = Path.from_elements([Line(4.0), LaneChange(length=8.0, width=1.6), Arc(radius=6.0, angle=0.8), Line(4.0)],
                              start=(0.0, 1.8), heading=0.0)
    yaw, x_P, y_P = math.radians(12.0), 6.2, 0.9
    roll, steer = math.radians(-8.0), math.radians(15.0)
    P, Q = contact_points(roll, steer, yaw=yaw, x_P=x_P, y_P=y_P)
    P, Q = P[:2], Q[:2]
    s0 = path.project(P)
    spacing = 1.6                      # = v * 0.4 s at 4 m/s
    pts = preview_points(path, s0, spacing)
    t_P = preview(path, s0, P, yaw, spacing)
    sQ = path.project(Q)
    PQ0 = path.position(sQ)

    plot_path(path, ax=ax, joints=False, label="path", color="0.55", lw=2.0)
    ex = np.array([math.cos(yaw), math.sin(yaw)])
    ey = np.array([-math.sin(yaw), math.cos(yaw)])
    # frame G
    arrow(ax, (0, 0), (1.5, 0), "k", r"$x_G$")
    arrow(ax, (0, 0), (0, 1.5), "k", r"$y_G$")
    ax.text(-0.45, -0.35, "G", fontsize=11, weight="bold")
    # bicycle as the segment P-Q
    ax.plot([P[0], Q[0]], [P[1], Q[1]], color="C3", lw=4, solid_capstyle="round", zorder=4)
    ax.plot(*P, "o", color="C3", ms=7, zorder=5)
    ax.plot(*Q, "o", color="C1", ms=6, zorder=5)
    ax.text(P[0] - 0.25, P[1] - 0.55, "P", color="C3", fontsize=11, weight="bold")
    ax.text(Q[0] + 0.05, Q[1] - 0.55, "Q", color="C1", fontsize=11, weight="bold")
    # frame C at P
    arrow(ax, P, 2.2 * ex, "C0", r"$x_C$")
    arrow(ax, P, 2.2 * ey, "C0", r"$y_C$")
    ax.plot([P[0], P[0] + 2.6], [P[1], P[1]], color="C0", ls=":", lw=1)
    ax.add_patch(ArcPatch(P, 4.4, 4.4, theta1=0, theta2=math.degrees(yaw), color="C0", lw=1))
    ax.text(P[0] + 2.3, P[1] + 0.08, r"$\Psi$", color="C0", fontsize=11)
    # nearest points and distances
    ax.plot([P[0], pts[0, 0]], [P[1], pts[0, 1]], color="C2", lw=1.4)
    ax.text(*(0.5 * (P + pts[0]) + np.array([-0.45, 0.0])), r"$t_0$", color="C2", fontsize=10)
    ax.plot(*PQ0, "s", color="C1", mfc="none", ms=6)
    ax.plot([Q[0], PQ0[0]], [Q[1], PQ0[1]], color="C1", lw=1, ls="--")
    ax.text(PQ0[0] - 0.55, PQ0[1] + 0.3, r"$P_{Q0}$", color="C1", fontsize=9)
    # preview points and their projections on y_C
    for k, (pt, t) in enumerate(zip(pts, t_P)):
        foot = pt - np.dot(pt - P, ey) * ey          # point on the x_C axis line
        ax.plot(*pt, "o", color="C4", mfc="white", ms=7, zorder=5)
        ax.plot([foot[0], pt[0]], [foot[1], pt[1]], color="C4", lw=1, ls="--")
        ax.text(pt[0] + 0.1, pt[1] + 0.3, rf"$P_{{P{k}}}$", color="C4", fontsize=9)
        if k:
            mid = 0.5 * (foot + pt)
            ax.text(mid[0] + 0.12, mid[1] - 0.05, rf"$t_{{P{k}}}$", color="C4", fontsize=8)
    ax.plot([P[0], P[0] + 9.5 * ex[0]], [P[1], P[1] + 9.5 * ex[1]], color="C0", lw=0.6, ls="-.")
    ax.annotate("", xy=pts[2], xytext=pts[1], arrowprops=dict(arrowstyle="<->", color="0.3", lw=0.8,
                                                              connectionstyle="arc3,rad=0.3"))
    ax.text(*(0.5 * (pts[1] + pts[2]) + np.array([0.0, 0.55])), r"$\Delta s$", fontsize=9, color="0.3")
    ax.set_xlim(-0.8, 14.5)
    ax.set_ylim(-0.8, 4.6)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend().remove() if ax.get_legend() else None
    ax.set_title("top view: frames G and C, distance $t_0$, preview $t_{P0..P4}$ (projections on $y_C$)",
                 fontsize=10)


def rear_view(ax):
    """Looking forward along x_C from behind: y_C to the left, z up; roll phi > 0 leans right (-y_C)."""
    phi = math.radians(20.0)
    # the rear wheel seen edge-on: a line from P through the hub, leaning by phi
    h = 1.2
    top = np.array([-h * math.sin(phi), h * math.cos(phi)])  # screen x = -y_C (right), y = z
    # screen coordinates: horizontal axis = -y_C so that "right" is to the right on the page
    ax.plot([0, -top[0]], [0, top[1]], color="C3", lw=5, solid_capstyle="round")
    ax.plot([0, 0], [0, 1.3], color="0.5", ls=":")
    ax.add_patch(ArcPatch((0, 0), 1.2, 1.2, theta1=90 - math.degrees(phi), theta2=90, color="C0"))
    ax.text(0.12, 0.72, r"$\varphi$", color="C0", fontsize=12)
    ax.plot([-1.0, 1.0], [0, 0], color="k", lw=1)
    arrow(ax, (-0.9, 0.05), (0, 0.5), "k", r"$z$")
    arrow(ax, (-0.9, 0.05), (-0.0, 0.0), "k")
    ax.annotate("", xy=(-0.5, 0.05), xytext=(-0.9, 0.05), arrowprops=dict(arrowstyle="<|-", color="k"))
    ax.text(-0.45, 0.12, r"$y_C$", fontsize=10)
    ax.plot(0, 0, "o", color="C3")
    ax.text(0.05, -0.15, "P", color="C3", weight="bold")
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylim(-0.3, 1.45)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(r"from behind: roll $\varphi$ about $x_C$" + "\n" + r"($\varphi > 0$ leans right, to $-y_C$)",
                 fontsize=10)


def steer_view(ax):
    """Top view of the front: steer delta > 0 turns the front wheel to the left (+y)."""
    d = math.radians(25.0)
    ax.plot([-1.2, 0.0], [0, 0], color="C3", lw=5, solid_capstyle="round")       # frame towards the head
    w = 0.55
    ax.plot([-w * math.cos(d), w * math.cos(d)], [-w * math.sin(d), w * math.sin(d)], color="C1", lw=6,
            solid_capstyle="round")                                                 # front wheel
    ax.plot([0, 0.8], [0, 0], color="0.5", ls=":")
    ax.add_patch(ArcPatch((0, 0), 1.3, 1.3, theta1=0, theta2=math.degrees(d), color="C0"))
    ax.text(0.7, 0.12, r"$\delta$", color="C0", fontsize=12)
    arrow(ax, (-1.2, -0.55), (0.45, 0), "k", r"$x_C$")
    arrow(ax, (-1.2, -0.55), (0, 0.45), "k", r"$y_C$")
    ax.set_xlim(-1.4, 1.0)
    ax.set_ylim(-0.7, 0.75)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(r"from above: steer $\delta$" + "\n" + r"($\delta > 0$ turns the front wheel left)", fontsize=10)


def main(out: FilePath = OUT) -> FilePath:
    fig = plt.figure(figsize=(12, 4.6))
    gs = fig.add_gridspec(2, 2, width_ratios=[3.2, 1.0])
    top_view(fig.add_subplot(gs[:, 0]))
    rear_view(fig.add_subplot(gs[0, 1]))
    steer_view(fig.add_subplot(gs[1, 1]))
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(main())
