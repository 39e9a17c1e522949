"""A fast linear stand-in for rides: the design model in path-relative coordinates.

Used by the tests and for quick tuning without Exudyn. The lateral state is taken relative to a
path of curvature kappa(s): x = [e_y, e_yaw, roll, steer, roll_rate, steer_rate], e_y the
offset of P from the path (m, > 0 = left of it), e_yaw the heading error (rad). One step:

    x+ = A x + B u - [kappa (v dt)^2 / 2, kappa v dt, 0, 0, 0, 0]

(the reference turns under the bicycle). The preview the controller sees is computed from exact
geometry of the path ahead (nearest point at the current arc length s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whipple_rl.control.models import LinearModels


def preview_from_geometry(e_y: float, e_yaw: float, curvature, s: float, spacing: float,
                          n: int = 4, substeps: int = 50) -> np.ndarray:
    """t_P0..t_Pn for a bicycle at offset e_y / heading error e_yaw from the path point at arc s.

    curvature: callable kappa(s) (1/m) or a constant. The path starts at the origin of a local
    frame along x; points at arc s + i * spacing are projected on the bicycle's lateral axis.
    """
    kfun = curvature if callable(curvature) else (lambda _s, k=float(curvature): k)
    pts = [np.zeros(2)]
    pos = np.zeros(2)
    heading = 0.0
    h = spacing / substeps
    for _ in range(n):
        for _k in range(substeps):  # midpoint integration of the path
            sm = s + (len(pts) - 1) * spacing + (_k + 0.5) * h
            km = kfun(sm)
            hm = heading + 0.5 * h * km
            pos = pos + h * np.array([np.cos(hm), np.sin(hm)])
            heading += h * km
        pts.append(pos.copy())
    pts = np.array(pts)
    # bicycle at (0, e_y), heading e_yaw: lateral axis (-sin, cos)
    return -np.sin(e_yaw) * pts[:, 0] + np.cos(e_yaw) * (pts[:, 1] - e_y)


@dataclass
class StandinRide:
    x: np.ndarray       # (n+1, 6) path-relative lateral states
    u: np.ndarray       # (n,) delta_set
    s: np.ndarray       # (n+1,) arc length of the nearest path point


def ride_linear(controller, models: LinearModels, speed: float, curvature=0.0, x0=None,
                steps: int = 400, settings_obs=None) -> StandinRide:
    """Closed loop of ``controller`` (a policy) on the linear model at a grid ``speed``.

    The observation is assembled for the controller's settings: minimal coordinates with the
    lateral state (yaw = e_yaw, y_P = e_y, x_P = s; wheel angles 0, theta_F_rate = v / rF), or for
    ``rel`` the lateral state itself (lateral_offset = e_y, heading_error = e_yaw, speed = v), and
    the exact-geometry preview.
    """
    from whipple_rl.settings import PREVIEW_TIME, get_settings

    A, B = models.at(speed)
    dt = models.dt
    st = get_settings(controller.settings)
    spacing = speed * PREVIEW_TIME if st.preview_spacing == "velocity" else float(st.preview_spacing)
    kfun = curvature if callable(curvature) else (lambda _s, k=float(curvature): k)
    names = controller.feature_names
    idx = {n: i for i, n in enumerate(names)}
    x = np.zeros(6) if x0 is None else np.asarray(x0, dtype=float).copy()
    s = 0.0
    xs, us, ss = [x.copy()], [], [s]
    rF = getattr(controller, "front_wheel_radius", 0.35)
    for _ in range(steps):
        obs = np.zeros(len(names))
        if "lateral_offset" in idx:   # the path-relative observation (rel)
            obs[idx["lateral_offset"]], obs[idx["heading_error"]] = x[0], x[1]
            obs[idx["speed"]] = speed
        else:
            obs[idx["x_P"]] = s
            obs[idx["y_P"]] = x[0]
            if "yaw" in idx:
                obs[idx["yaw"]] = x[1]
            else:
                obs[idx["yaw_x"]], obs[idx["yaw_y"]] = np.cos(x[1]), np.sin(x[1])
            obs[idx["theta_F_rate"]] = speed / rF
        for k, name in ((2, "roll"), (3, "steer"), (4, "roll_rate"), (5, "steer_rate")):
            obs[idx[name]] = x[k]
        t = preview_from_geometry(x[0], x[1], kfun, s, spacing)
        for i, ti in enumerate(t):
            obs[idx[f"t_P{i}"]] = ti
        u = float(np.asarray(controller(obs)).reshape(-1)[0])
        k = kfun(s + 0.5 * speed * dt)
        x = A @ x + B * u
        x[0] -= k * (speed * dt) ** 2 / 2
        x[1] -= k * speed * dt
        s += speed * dt
        xs.append(x.copy())
        us.append(u)
        ss.append(s)
    return StandinRide(np.array(xs), np.array(us), np.array(ss))
