"""Gain-scheduled discrete LQR path follower with curvature feed-forward.

The controller acts like an agent: it reads the observation of any of the paper's settings
(minimal coordinates and the path preview t_P0..t_P4) or of the path-relative ``rel`` (it reads
the speed there instead of the front wheel rate) and returns the steering set angle
delta_set (rad) for the next control period (0.05 s) of the PD steering drive.

Per scheduled speed v the design model is the discrete linear model x+ = A x + B u of
:mod:`whipple_rl.control.models`, x = [y, yaw, roll, steer, roll_rate, steer_rate] relative to a
straight reference, u = delta_set. The feedback gain K(v) minimises
sum(x' Q x + R u^2) (scipy.linalg.solve_discrete_are); K, the steady-turn feed-forward and the
steady-turn state are interpolated linearly in v between grid speeds.

Control law, with the path estimated from the preview (see :func:`estimate_path`):

    x      = [-t_P0, heading error, roll, steer, roll_rate, steer_rate]
    kappa  = path curvature ahead (from the preview points)
    u      = u_ss(v) kappa - K(v) (x - x_ss(v) kappa)

where (x_ss kappa, u_ss kappa) is the linear model's steady turn of curvature kappa at speed v
(constant roll/steer, yaw rate v kappa). Sign conventions are those of the simulation
(z up; t_P > 0: the path lies to the left of the bicycle).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.linalg import solve_discrete_are

from whipple_rl.control.models import N_STATE, STATE_NAMES, LinearModels

#: steering set angle limit (rad) = radians(70), the paper's action interval
STEER_SET_LIMIT = float(np.radians(70.0))
#: front wheel radius of the benchmark bicycle (m): speed = theta_F_rate * rF
FRONT_WHEEL_RADIUS = 0.35
#: benchmark geometry used by the energy speed estimate: wheelbase w (m), steer axis tilt (rad)
WHEELBASE = 1.02
STEER_AXIS_TILT = float(np.pi / 10.0)
#: height of the whole bicycle's centre of mass, upright (m): masses R 2, B 85, H 4, F 3 kg at
#: heights 0.3, 0.9, 0.7, 0.35 m
COM_HEIGHT = (2.0 * 0.3 + 85.0 * 0.9 + 4.0 * 0.7 + 3.0 * 0.35) / 94.0
GRAVITY = 9.81


def energy_speed(front_speed, roll, steer, wheelbase: float = WHEELBASE, tilt: float = STEER_AXIS_TILT,
                 com_height: float = COM_HEIGHT, gravity: float = GRAVITY, xp=np):
    """Upright-equivalent forward speed (m/s) of the unpowered bicycle from one observation.

    The observed speed rF * theta_F_rate swings with the lean in a turn: the front wheel runs outside
    the rear one, the centre of mass (inside the turn) moves slower than the contact point P, and
    leaning converts height into speed. Undone here, to first order in the geometry:

        delta_e = atan(tan(steer) cos(tilt) / cos(roll))   front wheel heading in the ground plane
        v_P     = front_speed cos(delta_e)                 rear contact speed
        v_com   = v_P (1 + h sin(roll) tan(delta_e) / w)   centre of mass on its own radius
        v       = sqrt(v_com^2 - 2 g h (1 - cos(roll)))    energy: the upright speed

    (roll > 0 leans right, steer > 0 turns left: simulation signs). Nearly constant over a ride
    (5.93..6.05 m/s where the observed speed swung 5.75..7.48 m/s at 6 m/s on a R = 10 m circle),
    so the gains and the feed-forward do not follow the lean-induced swings, which otherwise close
    a destabilising loop (deeper lean -> higher observed speed -> deeper lean reference).

    ``xp``: the array module, numpy (default; arrays or scalars) or torch (tensors of one dtype).
    """
    if xp is np:
        front_speed, roll, steer = (np.asarray(a, dtype=float) for a in (front_speed, roll, steer))
    v = front_speed
    de = xp.arctan(xp.tan(xp.clip(steer, -1.4, 1.4)) * math.cos(tilt) / xp.cos(xp.clip(roll, -1.4, 1.4)))
    v_com = v * xp.cos(de) * (1.0 + com_height * xp.sin(roll) * xp.tan(de) / wheelbase)
    v2 = v_com ** 2 - 2.0 * gravity * com_height * (1.0 - xp.cos(roll))
    est = xp.sign(v_com) * xp.sqrt(xp.clip(v2, 0.0, None))
    # far from upright straight running (falling, steer beyond 60 deg) the first-order geometry
    # breaks down: keep the estimate within [0.75, 1.1] of the measured speed
    lo, hi = xp.minimum(0.75 * v, 1.1 * v), xp.maximum(0.75 * v, 1.1 * v)
    return xp.clip(est, lo, hi)
#: the paper's evaluation range of forward speeds (m/s)
EVALUATION_SPEEDS = (2.0, 7.0)


# ----------------------------------------------------------------------------------- LQR design
def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR: gain K (m, n) for u = -K x minimising sum x'Qx + u'Ru, and the DARE solution P."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B[:, None]
    R = np.atleast_2d(np.asarray(R, dtype=float))
    P = solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


def steady_turn(A: np.ndarray, B: np.ndarray, speed: float, dt: float) -> tuple[np.ndarray, float]:
    """Steady turn of unit curvature (1/m) of the linear model at ``speed``.

    Returns (x_ss, u_ss): lateral state [0, 0, roll, steer, 0, 0] and delta_set per unit curvature
    such that roll, steer are constant and the yaw advances by speed * dt per step.
    (Roll and steer rates are zero in the fixed point of the roll/steer sub-model.)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    sub = slice(2, N_STATE)
    Az, Bz = A[sub, sub], B[sub]
    G = np.linalg.solve(np.eye(N_STATE - 2) - Az, Bz)  # sub-state per unit delta_set
    yaw_per_u = float(A[1, sub] @ G + B[1])  # yaw increment per step per unit delta_set
    if abs(yaw_per_u) < 1e-12:
        raise ValueError(f"the linear model at {speed} m/s cannot turn (yaw increment per input is 0)")
    u_ss = speed * dt / yaw_per_u
    x_ss = np.zeros(N_STATE)
    x_ss[sub] = G * u_ss
    x_ss[4:] = 0.0  # exact fixed point has zero rates; remove round-off
    return x_ss, float(u_ss)


@dataclass(frozen=True)
class LQRWeights:
    """Diagonal LQR weights on x = [y, yaw, roll, steer, roll_rate, steer_rate] and on u = delta_set.

    Bryson's rule (weight = 1 / acceptable deviation^2); y and u then tuned on rides with the
    Exudyn bicycle (benchmark path and random part-4 paths, 2..7 m/s; docs/baseline.md):

    - y 1/(0.04 m)^2 and u 1/(0.1 rad)^2: the path distance is what is scored, so y is weighted
      hard. Their ratio sets the loop's aggressiveness: y/u above about 10 (e.g. 1/(0.03 m)^2
      with 1/(0.3 rad)^2) follows the benchmark path closer (mean distance 0.041 m instead of
      0.045 m at 7 m/s) but saturates the +-70 deg set angle and falls when a random path starts
      with a sharp lane change; 6.25 keeps a margin. Below about 3 the mean distance grows.
    - yaw 1/(0.2 rad)^2: damps the path loop; the heading error comes from the preview fit.
    - roll 1/(0.1 rad)^2, roll_rate 1/(0.5 rad/s)^2: keep the lean near the steady-turn lean;
      the weave is unstable below 4.3 m/s and the stiff drive makes the bicycle unstable at all
      speeds (open-loop spectral radius > 1 everywhere on the grid).
    - steer 1/(0.5 rad)^2, steer_rate 1/(3 rad/s)^2: small, the PD drive damps the steering.
    """

    y: float = 1.0 / 0.04 ** 2
    yaw: float = 1.0 / 0.2 ** 2
    roll: float = 1.0 / 0.1 ** 2
    steer: float = 1.0 / 0.5 ** 2
    roll_rate: float = 1.0 / 0.5 ** 2
    steer_rate: float = 1.0 / 3.0 ** 2
    u: float = 1.0 / 0.1 ** 2

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"weight {name} must be finite and >= 0, got {value!r}")
        if not self.u > 0:
            raise ValueError(f"weight u must be > 0, got {self.u!r}")

    @property
    def Q(self) -> np.ndarray:
        return np.diag([self.y, self.yaw, self.roll, self.steer, self.roll_rate, self.steer_rate])

    @property
    def R(self) -> np.ndarray:
        return np.array([[self.u]])


@dataclass
class GainSchedule:
    """LQR gains and steady-turn feed-forward on a speed grid, interpolated linearly in speed.

    Speeds outside [speeds[0], speeds[-1]] by more than ``tolerance`` (m/s) raise ValueError
    (``out_of_range="error"``) or are clamped to the nearest grid speed with a RuntimeWarning
    (``out_of_range="clamp"``). Within ``tolerance`` they are clamped silently: the gain of the
    nearest grid speed is then the design gain up to that tolerance. :meth:`interpolate` can
    exempt single entries from the error (``lenient``): they are clamped with the warning.
    """

    speeds: np.ndarray
    K: np.ndarray          # (n, 6)
    x_ss: np.ndarray       # (n, 6) steady-turn state per unit curvature
    u_ss: np.ndarray       # (n,) steady-turn delta_set per unit curvature
    closed_loop_eigenvalues: np.ndarray  # (n, 6) eigenvalues of A - B K
    out_of_range: str = "error"
    tolerance: float = 0.1

    def __post_init__(self) -> None:
        if self.out_of_range not in ("error", "clamp"):
            raise ValueError(f"out_of_range must be 'error' or 'clamp', got {self.out_of_range!r}")
        if not self.tolerance >= 0:
            raise ValueError(f"tolerance must be >= 0, got {self.tolerance!r}")

    @classmethod
    def design(cls, models: LinearModels, weights: LQRWeights, **kwargs) -> "GainSchedule":
        n = models.speeds.size
        K = np.zeros((n, N_STATE))
        x_ss = np.zeros((n, N_STATE))
        u_ss = np.zeros(n)
        eig = np.zeros((n, N_STATE), dtype=complex)
        for i, v in enumerate(models.speeds):
            A, B = models.A[i], models.B[i]
            Ki, _ = dlqr(A, B, weights.Q, weights.R)
            K[i] = Ki[0]
            x_ss[i], u_ss[i] = steady_turn(A, B, v, models.dt)
            eig[i] = np.linalg.eigvals(A - np.outer(B, K[i]))
        return cls(models.speeds.copy(), K, x_ss, u_ss, eig, **kwargs)

    @property
    def spectral_radii(self) -> np.ndarray:
        return np.abs(self.closed_loop_eigenvalues).max(axis=1)

    def checked_speed(self, speed, lenient=None) -> np.ndarray:
        """Speeds clamped into the grid; raises or warns as documented for out-of-range speeds.

        lenient: optional bool mask (broadcast to ``speed``) of entries that are clamped with a
        RuntimeWarning instead of raising, also with ``out_of_range="error"``.
        """
        v = np.asarray(speed, dtype=float)
        if not np.isfinite(v).all():
            raise ValueError(f"speed must be finite, got {speed!r}")
        lo, hi = float(self.speeds[0]), float(self.speeds[-1])
        outside = (v < lo - self.tolerance) | (v > hi + self.tolerance)
        if np.any(outside):
            strict = outside if lenient is None else outside & ~np.broadcast_to(np.asarray(lenient, bool), v.shape)
            if self.out_of_range == "error" and np.any(strict):
                bad = v[strict] if v.ndim else v
                raise ValueError(
                    f"speed {np.round(np.atleast_1d(bad)[:3], 3).tolist()} m/s is outside the scheduled range "
                    f"[{lo}, {hi}] m/s (tolerance {self.tolerance} m/s); schedule more speeds "
                    f"(LQRController(speeds=...)) or pass out_of_range='clamp' to use the nearest grid "
                    f"speed's gains")
            bad = v[outside] if v.ndim else v
            warnings.warn(f"speed {np.round(np.atleast_1d(bad)[:3], 3).tolist()} m/s is outside the scheduled "
                          f"range [{lo}, {hi}] m/s (tolerance {self.tolerance} m/s); using the gains of the "
                          f"nearest grid speed (extrapolation)", RuntimeWarning, stacklevel=3)
        return np.clip(v, lo, hi)

    def interpolate(self, speed, lenient=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K, x_ss, u_ss) at ``speed`` (scalar or array): shapes (..., 6), (..., 6), (...).

        lenient: see :meth:`checked_speed`.
        """
        v = self.checked_speed(speed, lenient)
        if self.speeds.size == 1:
            shape = v.shape
            return (np.broadcast_to(self.K[0], shape + (N_STATE,)).copy(),
                    np.broadcast_to(self.x_ss[0], shape + (N_STATE,)).copy(),
                    np.full(shape, self.u_ss[0]))
        # fractional index into the grid
        i = np.clip(np.searchsorted(self.speeds, v, side="right") - 1, 0, self.speeds.size - 2)
        w = (v - self.speeds[i]) / (self.speeds[i + 1] - self.speeds[i])
        w = w[..., None]
        K = (1 - w) * self.K[i] + w * self.K[i + 1]
        x = (1 - w) * self.x_ss[i] + w * self.x_ss[i + 1]
        u = (1 - w[..., 0]) * self.u_ss[i] + w[..., 0] * self.u_ss[i + 1]
        return K, x, u


# -------------------------------------------------------------------------------- preview use
@dataclass(frozen=True)
class PreviewUse:
    """How the controller reads the path from the preview t_P0..t_Pn.

    The preview points lie at arc lengths sigma_i = i * ds along the path from P_P0 (ds from the
    settings: v * 0.4 s or a constant distance); t_Pi is their lateral coordinate in the yaw frame.
    t_P0 gives the offset directly; heading and curvature come from a least-squares fit of the
    points 1..m (t_P0 held exact), m = ``points``, or with ``points=None`` (default) the fewest
    points that reach ``horizon`` seconds of travel ahead (m = ceil(v horizon / ds), at least 2,
    at most all): 3 points (1.2 s) with the velocity-scaled spacing of the paper's settings,
    2..4 with the constant 2 m spacing (alt2) depending on the speed. A longer fit averages the
    curvature too far ahead (turns in early), a shorter one sees curvature changes late
    (benchmark path, 4.5 m/s: mean distance 0.014 m with 3 points, 0.021 m with 4, 0.042 m with 2).

    fit="arc" (default): a circular arc t(sigma) = t_P0 + (cos h - cos(h + kappa sigma)) / kappa with
      relative heading h and curvature kappa (Gauss-Newton from the quadratic fit); exact on lines
      and arcs, also when the preview turns through a large angle (7 m/s on R = 8 m: 80 deg).
    fit="quadratic": t = t_P0 + a sigma + b sigma^2, h = asin(a), kappa = 2 b / cos h (small angles).
    fit="cubic": adds c sigma^3; kappa(sigma) = (2 b + 6 c sigma) / cos h read at
      sigma = v * ``curvature_lookahead`` (s).
    feedforward: False drops the curvature feed-forward (pure feedback on offset and heading).
    max_curvature: the feed-forward curvature is clipped to +-max_curvature (1/m).
    """

    fit: str = "arc"
    points: "int | None" = None
    horizon: float = 1.2
    curvature_lookahead: float = 0.4
    feedforward: bool = True
    max_curvature: float = 0.25

    @property
    def min_points(self) -> int:
        """Fewest preview points after t_P0 the fit needs."""
        return 3 if self.fit == "cubic" else 2

    def __post_init__(self) -> None:
        if self.fit not in ("arc", "quadratic", "cubic"):
            raise ValueError(f"fit must be 'arc', 'quadratic' or 'cubic', got {self.fit!r}")
        need = self.min_points
        if self.points is not None and not (isinstance(self.points, (int, np.integer)) and self.points >= need):
            raise ValueError(f"points must be None or an integer >= {need} for fit={self.fit!r}, "
                             f"got {self.points!r}")
        if not (np.isfinite(self.horizon) and self.horizon > 0):
            raise ValueError(f"horizon must be > 0 s, got {self.horizon!r}")
        if not self.curvature_lookahead >= 0:
            raise ValueError(f"curvature_lookahead must be >= 0 s, got {self.curvature_lookahead!r}")
        if not self.max_curvature > 0:
            raise ValueError(f"max_curvature must be > 0, got {self.max_curvature!r}")


def _arc_lateral(sigma, h, k, xp=np):
    """Lateral coordinate of an arc (heading h, curvature k) after arc length sigma, from 0."""
    half = 0.5 * k * sigma
    return sigma * xp.sin(h + half) * xp.sinc(half / math.pi)


def estimate_path(t: np.ndarray, spacing, use: PreviewUse = PreviewUse(), speed=None):
    """Offset, heading error and curvature of the path from the preview.

    t: (..., n+1) preview t_P0..t_Pn (m, yaw frame, > 0 = path to the left).
    spacing: preview distance ds (m), scalar or (...,).
    Returns (offset, heading_error, curvature), each (...,): offset = -t_P0 (m, the bicycle's
    lateral position relative to the path, > 0 = bicycle left of the path; -t_P0 / cos(heading)), heading_error = yaw of
    the bicycle minus the path's tangent angle at P_P0 (rad), curvature of the path (1/m, > 0 =
    turning left).
    """
    t = np.asarray(t, dtype=float)
    n = t.shape[-1] - 1
    ds = np.asarray(spacing, dtype=float)
    if np.any(~(ds > 0)):
        raise ValueError(f"preview spacing must be > 0 m, got {spacing!r}")
    if n < use.min_points:
        raise ValueError(f"the preview has {n} points after t_P0; fit={use.fit!r} needs {use.min_points}")
    if use.points is not None:
        if use.points > n:
            raise ValueError(f"PreviewUse.points={use.points} but the preview has only {n} points after t_P0")
        return fit_preview(t, ds, use.points, use, speed)
    if speed is None:
        raise ValueError("PreviewUse(points=None) chooses the points by speed: pass speed")
    m = np.broadcast_to(preview_points(use, np.abs(np.asarray(speed, dtype=float)) / ds, n), t.shape[:-1])
    out = None
    for k in np.unique(m):
        res = fit_preview(t, ds, int(k), use, speed)
        if out is None:
            out = [np.array(r, dtype=float, copy=True) for r in res]
        else:
            sel = m == k
            for o, r in zip(out, res):
                o[sel] = np.broadcast_to(r, o.shape)[sel]
    return tuple(o[()] if o.ndim == 0 else o for o in out)


def preview_points(use: PreviewUse, rate, n: int):
    """Points after t_P0 that the fit uses with ``PreviewUse(points=None)``: the fewest that reach
    ``use.horizon`` seconds of travel, ceil(horizon * rate), clipped to [use.min_points, n]; ``rate``
    = speed / preview spacing (1/s, scalar or array; 1 / 0.4 s with the velocity-scaled spacing)."""
    return np.clip(np.ceil(np.asarray(rate, dtype=float) * use.horizon - 1e-9), use.min_points, n).astype(int)


def fit_preview(t, ds, m: int, use: PreviewUse, speed=None, xp=np):
    """:func:`estimate_path` with a fixed number m of preview points after t_P0.

    ``xp``: the array module of ``t``, ``ds`` and ``speed``: numpy (default) or torch (float64
    tensors: the arc fit's finite differences need double precision). One implementation serves
    :class:`LQRController` (numpy) and :class:`whipple_rl.control.lqr_module.LQRModule` (torch).
    """
    i = np.arange(1, m + 1, dtype=float)
    order = 3 if use.fit == "cubic" else 2
    X = np.stack([i ** p for p in range(1, order + 1)], axis=1)  # (points, order), in units of ds
    rel = t[..., 1:m + 1] - t[..., :1]
    pinv_t = np.linalg.pinv(X).T
    if xp is not np:
        pinv_t, i = xp.as_tensor(pinv_t, dtype=t.dtype), xp.as_tensor(i, dtype=t.dtype)
    coef = rel @ pinv_t  # (..., order): coefficients in powers of i
    a = coef[..., 0] / ds
    b = coef[..., 1] / ds ** 2
    s = xp.clip(a, -0.99, 0.99)
    h = xp.arcsin(s)  # path tangent relative to the bicycle's yaw
    cos_h = xp.sqrt(1.0 - s ** 2)
    if use.fit == "cubic":
        c = coef[..., 2] / ds ** 3
        v = xp.zeros_like(ds) if speed is None else speed
        sigma = xp.minimum(v * use.curvature_lookahead, m * ds)
        kappa = (2.0 * b + 6.0 * c * sigma) / cos_h
    else:
        kappa = 2.0 * b / cos_h
        if use.fit == "arc":
            h, kappa = _fit_arc(rel, ds[..., None] * i, h, kappa, xp=xp)
    # P_P0 - P is normal to the path: its projection on the yaw frame's y-axis is -offset cos(h)
    return -t[..., 0] / xp.cos(h), -h, kappa


def _fit_arc(rel, sigma, h, k, iterations: int = 6, xp=np):
    """Gauss-Newton fit of (heading h, curvature k) of an arc through the points (sigma, rel)."""
    eh, ek = 1e-6, 1e-7
    for _ in range(iterations):
        f = _arc_lateral(sigma, h[..., None], k[..., None], xp)
        r = rel - f
        jh = (_arc_lateral(sigma, h[..., None] + eh, k[..., None], xp) - f) / eh
        jk = (_arc_lateral(sigma, h[..., None], k[..., None] + ek, xp) - f) / ek
        # normal equations of the 2-parameter problem, solved in closed form
        a11 = xp.sum(jh * jh, -1)
        a12 = xp.sum(jh * jk, -1)
        a22 = xp.sum(jk * jk, -1)
        b1 = xp.sum(jh * r, -1)
        b2 = xp.sum(jk * r, -1)
        det = a11 * a22 - a12 ** 2
        ok = xp.abs(det) > 1e-18
        det = xp.where(ok, det, 1.0)
        dh = xp.where(ok, (a22 * b1 - a12 * b2) / det, 0.0)
        dk = xp.where(ok, (a11 * b2 - a12 * b1) / det, 0.0)
        h = xp.clip(h + dh, -1.4, 1.4)
        k = xp.clip(k + dk, -2.0, 2.0)
    return h, k


# ------------------------------------------------------------------------------ observation
@dataclass(frozen=True)
class ObservationLayout:
    """Indices of the entries the controller reads, found by name in ``feature_names(settings)``.

    The forward speed comes from ``theta_F_rate`` (rad/s, the paper's state: speed = rF * rate) or,
    when the observation has no wheel rate (the path-relative ``rel``), from ``speed`` (m/s);
    ``speed_is_rate`` says which. Offset, heading error and curvature always come from the preview.
    """

    names: tuple
    roll: int
    steer: int
    roll_rate: int
    steer_rate: int
    speed: int
    speed_is_rate: bool
    preview: tuple

    @classmethod
    def from_names(cls, names) -> "ObservationLayout":
        names = tuple(names)
        missing = [k for k in ("roll", "steer", "roll_rate", "steer_rate", "t_P0", "t_P1") if k not in names]
        if "theta_F_rate" not in names and "speed" not in names:
            missing.append("theta_F_rate or speed")
        if missing:
            raise ValueError(f"observation names lack {missing}: {names}")
        preview = []
        k = 0
        while f"t_P{k}" in names:
            preview.append(names.index(f"t_P{k}"))
            k += 1
        rate = "theta_F_rate" in names
        return cls(names, names.index("roll"), names.index("steer"), names.index("roll_rate"),
                   names.index("steer_rate"), names.index("theta_F_rate" if rate else "speed"), rate,
                   tuple(preview))


# ------------------------------------------------------------------------------ controller
class LQRController:
    """Gain-scheduled LQR path follower with the policy interface.

    ``LQRController(settings="prop")(obs)`` -> delta_set (rad), obs of shape (..., n_obs).

    settings: settings name or Settings (observation layout and preview spacing).
    weights: :class:`LQRWeights` (or a dict of its fields).
    speeds: scheduled speeds (m/s); must lie on the model grid (default: the whole grid).
    models: :class:`LinearModels` or a path to a cache (default: the shipped lqr_models.npz,
      finite differences of the Exudyn bicycle with the PD drive).
    preview: :class:`PreviewUse` (or a dict of its fields).
    out_of_range: what a scheduling speed outside [speeds[0], speeds[-1]] +- ``speed_tolerance``
      (m/s) does (no gain is ever extrapolated silently):

      - ``"auto"`` (default): ValueError while the bicycle is in the controller's linear region
        (|roll| <= ``linear_region[0]`` and |steer| <= ``linear_region[1]``): a ride at an
        unscheduled speed fails at its first step, which is upright. Outside that region (the
        bicycle is falling: height turns into speed and the steer slews, so the observed speed
        can leave the range in the last steps of a crash) the gains of the nearest grid speed are
        used with a RuntimeWarning, and the ride ends as the failure it is (|roll| > 45 deg or
        distance > 3.5 m) instead of with an exception.
      - ``"error"``: ValueError for every out-of-range speed, in any state.
      - ``"clamp"``: the nearest grid speed's gains with a RuntimeWarning, in any state.
    linear_region: (|roll|, |steer|) bounds (rad) of the ``"auto"`` rule; default (0.35, 0.5),
      about 20 and 29 deg: the default grid 1..11 m/s is only left far outside them.
    speed_estimate: "energy" (default): gains and feed-forward are scheduled on :func:`energy_speed`,
      the upright-equivalent speed; "measured": on rF * theta_F_rate directly (swings with the lean
      and destabilises deep turns above about 5.5 m/s). The preview spacing always uses the
      measured speed, as the environment does.
    front_wheel_radius: rF (m) to convert theta_F_rate to speed.
    """

    def __init__(self, settings="prop", weights=None, speeds=None, models=None, preview=None,
                 out_of_range: str = "auto", speed_tolerance: float = 0.1,
                 speed_estimate: str = "energy", front_wheel_radius: float = FRONT_WHEEL_RADIUS,
                 linear_region=(0.35, 0.5)):
        from whipple_rl.settings import feature_names, get_settings

        self._settings = get_settings(settings)
        self.settings = self._settings.name
        self.feature_names = list(feature_names(self._settings))
        self.layout = ObservationLayout.from_names(self.feature_names)
        self.weights = weights if isinstance(weights, LQRWeights) else LQRWeights(**(weights or {}))
        self.preview = preview if isinstance(preview, PreviewUse) else PreviewUse(**(preview or {}))
        if self.preview.points is not None and self.preview.points > len(self.layout.preview) - 1:
            raise ValueError(f"preview.points={self.preview.points} exceeds the {len(self.layout.preview) - 1} "
                             f"preview points of settings {self.settings!r}")
        if models is None or not isinstance(models, LinearModels):
            models = LinearModels.load(models)
        if speeds is not None:
            speeds = np.sort(np.atleast_1d(np.asarray(speeds, dtype=float)))
            off = [float(v) for v in speeds if np.min(np.abs(models.speeds - v)) > 1e-9]
            if off:
                raise ValueError(
                    f"speeds {off} m/s are not on the model grid {models.speeds.tolist()}; "
                    f"linearise them first: models = whipple_rl.control.linearize.linearize_simulation(speeds) "
                    f"and pass LQRController(models=models)")
            models = models.subset(speeds)
        self.models = models
        if not front_wheel_radius > 0:
            raise ValueError(f"front_wheel_radius must be > 0 m, got {front_wheel_radius!r}")
        self.front_wheel_radius = float(front_wheel_radius)
        if speed_estimate not in ("energy", "measured"):
            raise ValueError(f"speed_estimate must be 'energy' or 'measured', got {speed_estimate!r}")
        self.speed_estimate = speed_estimate
        if out_of_range not in ("auto", "error", "clamp"):
            raise ValueError(f"out_of_range must be 'auto', 'error' or 'clamp', got {out_of_range!r}")
        self.out_of_range = out_of_range
        region = tuple(float(r) for r in np.ravel(linear_region))
        if len(region) != 2 or not all(np.isfinite(r) and r > 0 for r in region):
            raise ValueError(f"linear_region must be two angles > 0 rad (|roll|, |steer|), got {linear_region!r}")
        self.linear_region = region
        self.schedule = GainSchedule.design(models, self.weights,
                                            out_of_range="clamp" if out_of_range == "clamp" else "error",
                                            tolerance=speed_tolerance)

    # -- helpers
    @property
    def speeds(self) -> np.ndarray:
        return self.schedule.speeds

    def preview_spacing(self, speed) -> np.ndarray:
        """Preview distance ds (m) of the settings at ``speed`` (m/s)."""
        from whipple_rl.settings import PREVIEW_TIME

        sp = self._settings.preview_spacing
        v = np.asarray(speed, dtype=float)
        return v * PREVIEW_TIME if sp == "velocity" else np.full(v.shape, float(sp))

    def state_and_curvature(self, obs: np.ndarray):
        """(scheduling speed (...), lateral state x (..., 6), curvature (...)) read from observations."""
        obs = np.asarray(obs, dtype=float)
        if obs.shape[-1] != len(self.feature_names):
            raise ValueError(f"obs must have {len(self.feature_names)} entries in its last axis for "
                             f"settings {self.settings!r}, got shape {obs.shape}")
        if not np.isfinite(obs).all():
            raise ValueError("obs must be finite (found NaN or inf)")
        L = self.layout
        measured = obs[..., L.speed] * (self.front_wheel_radius if L.speed_is_rate else 1.0)
        t = obs[..., list(L.preview)]
        # the environment spaces the preview with the measured speed; a speed so low that the
        # preview collapses is reported by the schedule, not here
        ds = self.preview_spacing(np.maximum(np.abs(measured), 1e-3))
        offset, heading, kappa = estimate_path(t, ds, self.preview, speed=measured)
        x = np.stack([offset, heading, obs[..., L.roll], obs[..., L.steer], obs[..., L.roll_rate],
                      obs[..., L.steer_rate]], axis=-1)
        if self.speed_estimate == "energy":
            speed = energy_speed(measured, obs[..., L.roll], obs[..., L.steer])
        else:
            speed = measured
        return speed, x, kappa

    def action(self, obs: np.ndarray, return_info: bool = False):
        """delta_set (rad) for observations (..., n_obs); with ``return_info`` also a dict of the
        scheduling speed, the lateral state, the curvature estimate and the reference state."""
        speed, x, kappa = self.state_and_curvature(obs)
        lenient = None
        if self.out_of_range == "auto":  # far from upright: a crash in progress, not a bad speed
            lenient = (np.abs(x[..., 2]) > self.linear_region[0]) | (np.abs(x[..., 3]) > self.linear_region[1])
        K, x_ss, u_ss = self.schedule.interpolate(speed, lenient)
        if self.preview.feedforward:
            k = np.clip(kappa, -self.preview.max_curvature, self.preview.max_curvature)
        else:
            k = np.zeros_like(kappa)
        x_ref = x_ss * k[..., None]
        u = u_ss * k - np.sum(K * (x - x_ref), axis=-1)
        u = np.clip(u, -STEER_SET_LIMIT, STEER_SET_LIMIT)
        if return_info:
            return u, {"speed": speed, "state": x, "curvature": kappa, "reference": x_ref}
        return u

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Steering set angle delta_set (rad), shape obs.shape[:-1]."""
        return self.action(obs)

    def __repr__(self) -> str:
        return (f"LQRController(settings={self.settings!r}, speeds=[{self.speeds[0]}..{self.speeds[-1]}] "
                f"({self.speeds.size}), weights={self.weights}, preview={self.preview})")


def load_lqr(settings="prop", **kwargs) -> LQRController:
    """The baseline LQR policy for ``settings`` with the documented default tuning."""
    return LQRController(settings=settings, **kwargs)
