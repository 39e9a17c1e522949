"""Preview of the path ahead in the rider's yaw frame (paper section 3.2, fig. 5).

The C-frame is the yaw frame at the rear contact point P: x-axis (cos yaw, sin yaw), y-axis
(-sin yaw, cos yaw). P_P0 is the path point at arc length s0 (normally the nearest point to P, from
``Path.project``), P_Pk the point ``k * spacing`` further along the path. Beyond the end of an open
path the points continue straight along the end tangent; closed paths wrap around.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["preview", "preview_points"]


def _args(s0, rear_contact, yaw, spacing, n):
    s0 = float(s0)
    px, py = float(rear_contact[0]), float(rear_contact[1])
    yaw = float(yaw)
    spacing = float(spacing)
    if not (math.isfinite(s0) and math.isfinite(px) and math.isfinite(py) and math.isfinite(yaw)
            and math.isfinite(spacing)):
        raise ValueError(f"s0, rear_contact, yaw and spacing must be finite, got "
                         f"s0={s0!r}, rear_contact={tuple(rear_contact)!r}, yaw={yaw!r}, spacing={spacing!r}")
    if spacing < 0.0:
        raise ValueError(f"spacing must be >= 0 m, got {spacing!r}")
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    return s0, px, py, yaw, spacing, int(n)


def preview_points(path, s0: float, spacing: float, n: int = 4) -> np.ndarray:
    """The preview points P_P0 .. P_Pn ((n+1, 2), m, frame G) at arc lengths s0 + k * spacing."""
    s0, _, _, _, spacing, n = _args(s0, (0.0, 0.0), 0.0, spacing, n)
    return np.array([path._point(s0 + k * spacing) for k in range(n + 1)])


def preview(path, s0: float, rear_contact, yaw: float, spacing: float, n: int = 4) -> np.ndarray:
    """t_P0 .. t_Pn ((n+1,), m): the vectors from the rear contact point P (``rear_contact``, (2,) m
    in G) to the preview points P_Pk = path point at s0 + k * ``spacing`` (m), projected on the
    C-frame y-axis (-sin ``yaw``, cos ``yaw``). Positive: the path point lies to the left of the rider.
    """
    s0, px, py, yaw, spacing, n = _args(s0, rear_contact, yaw, spacing, n)
    return np.array(_lateral_offsets(path, s0, px, py, yaw, spacing, n))


def _lateral_offsets(path, s0: float, px: float, py: float, yaw: float, spacing: float, n: int) -> list:
    """``preview`` on checked python floats (list of n+1 floats, m): (P_Pk - P) . y_C with
    P = (px, py) and y_C = (-sin yaw, cos yaw)."""
    ey_x, ey_y = -math.sin(yaw), math.cos(yaw)
    point = path._point
    offsets = []
    for k in range(n + 1):
        x, y = point(s0 + k * spacing)
        offsets.append((x - px) * ey_x + (y - py) * ey_y)
    return offsets
