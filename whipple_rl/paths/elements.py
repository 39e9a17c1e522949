"""Path elements (paper section 3.1): straight lines, circular arcs and degree-5 lane changes.

Every element is described in its own *element frame*: it starts at the origin with its tangent along
+x, and is parametrised by its arc length ``u`` in m, ``0 <= u <= arc_length``. A
:class:`~whipple_rl.paths.path.Path` places the elements one after another, each one in the end pose
of the previous one (C1: position and tangent continuous, curvature may jump).

Lengths in m, angles in rad, curvature in 1/m (positive: turning left, i.e. counter-clockwise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numpy.polynomial.legendre import leggauss

__all__ = ["Element", "Line", "Arc", "LaneChange", "CubicSegment"]

_GL_X, _GL_W = leggauss(8)          # 8-point Gauss-Legendre on [-1, 1] (exact to degree 15)
_TABLE_STEP = 0.1                   # m: panel size of the arc-length tables of curved polynomials


def _check_positive(cls: str, name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{cls}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{cls}: {name} must be finite and > 0, got {value!r}")
    return v


def _check_finite(cls: str, name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{cls}: {name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{cls}: {name} must be finite, got {value!r}")
    return v


class Element:
    """Common interface of the path elements (element frame, arc length ``u`` in m).

    Subclasses provide ``arc_length`` (m), ``end_pose`` = (x, y, heading) at ``u = arc_length`` in the
    element frame, and the local evaluations below. ``u`` outside ``[0, arc_length]`` is clamped.
    """

    arc_length: float
    end_pose: Tuple[float, float, float]

    # -- scalar (pure python, fast for one query) --------------------------------------------------
    def _xy(self, u: float) -> Tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _theta(self, u: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _kappa(self, u: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _nearest(self, px: float, py: float, ua: float, ub: float, seed: float) -> Tuple[float, float]:
        """Nearest point to (px, py) (element frame) with ``ua <= u <= ub``: returns (u, squared distance)."""
        raise NotImplementedError  # pragma: no cover - abstract

    # -- vectorised ----------------------------------------------------------------------------------
    def local_position(self, u) -> np.ndarray:
        """Positions (..., 2) in the element frame at arc lengths ``u`` (m)."""
        raise NotImplementedError  # pragma: no cover - abstract

    def local_heading(self, u) -> np.ndarray:
        """Tangent angle (rad) in the element frame at arc lengths ``u``."""
        raise NotImplementedError  # pragma: no cover - abstract

    def local_curvature(self, u) -> np.ndarray:
        """Signed curvature (1/m, positive turns left) at arc lengths ``u``."""
        raise NotImplementedError  # pragma: no cover - abstract

    def _clamp(self, u):
        return np.clip(np.asarray(u, dtype=float), 0.0, self.arc_length)


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Line(Element):
    """Straight element of ``length`` m (paper: L)."""

    length: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", _check_positive("Line", "length", self.length))

    @property
    def arc_length(self) -> float:
        return self.length

    @property
    def end_pose(self) -> Tuple[float, float, float]:
        return (self.length, 0.0, 0.0)

    def _xy(self, u):
        return (u, 0.0)

    def _theta(self, u):
        return 0.0

    def _kappa(self, u):
        return 0.0

    def _nearest(self, px, py, ua, ub, seed):
        u = ua if px < ua else (ub if px > ub else px)
        dx = px - u
        return u, dx * dx + py * py

    def local_position(self, u):
        u = self._clamp(u)
        return np.stack([u, np.zeros_like(u)], axis=-1)

    def local_heading(self, u):
        return np.zeros_like(self._clamp(u))

    def local_curvature(self, u):
        return np.zeros_like(self._clamp(u))


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Arc(Element):
    """Circular element: signed ``radius`` m (positive turns left, negative right; paper: R) and
    swept ``angle`` > 0 rad (paper: Phi; 2 pi is a full circle, more is allowed).

    The heading changes by ``angle * sign(radius)``; the arc length is ``|radius| * angle``.
    """

    radius: float
    angle: float

    def __post_init__(self) -> None:
        r = _check_finite("Arc", "radius", self.radius)
        if r == 0.0:
            raise ValueError(f"Arc: radius must be non-zero (|radius| > 0), got {self.radius!r}")
        a = _check_finite("Arc", "angle", self.angle)
        if a == 0.0:
            raise ValueError(f"Arc: angle must be non-zero, got {self.angle!r}")
        if a < 0.0:
            raise ValueError(f"Arc: angle must be > 0 (the turn direction is the sign of radius), "
                             f"got {self.angle!r}")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "angle", a)

    @property
    def arc_length(self) -> float:
        return abs(self.radius) * self.angle

    @property
    def curvature(self) -> float:
        """Signed curvature 1/radius (1/m)."""
        return 1.0 / self.radius

    @property
    def end_pose(self) -> Tuple[float, float, float]:
        th = math.copysign(self.angle, self.radius)
        r = self.radius
        return (r * math.sin(th), r * (1.0 - math.cos(th)), th)

    def _xy(self, u):
        r = self.radius
        th = u / r
        return (r * math.sin(th), r * (1.0 - math.cos(th)))

    def _theta(self, u):
        return u / self.radius

    def _kappa(self, u):
        return 1.0 / self.radius

    def _nearest(self, px, py, ua, ub, seed):
        r = self.radius
        vx, vy = px, py - r                       # from the centre (0, r)
        if vx * vx + vy * vy < 1e-24:             # at the centre: every point is nearest
            u = min(max(seed, ua), ub)
        else:
            sg = 1.0 if r > 0 else -1.0
            up = math.atan2(vx * sg, -vy * sg) * r        # arc length of the foot point (mod 2 pi |r|)
            circ = 2.0 * math.pi * abs(r)
            k = math.ceil((ua - up) / circ)
            u = up + k * circ
            if u > ub:                            # foot point outside [ua, ub]: the nearer end
                da = self._d2(px, py, ua)
                db = self._d2(px, py, ub)
                return (ua, da) if da <= db else (ub, db)
        return u, self._d2(px, py, u)

    def _d2(self, px, py, u):
        x, y = self._xy(u)
        return (px - x) ** 2 + (py - y) ** 2

    def local_position(self, u):
        th = self._clamp(u) / self.radius
        return np.stack([self.radius * np.sin(th), self.radius * (1.0 - np.cos(th))], axis=-1)

    def local_heading(self, u):
        return self._clamp(u) / self.radius

    def local_curvature(self, u):
        return np.full_like(self._clamp(u), 1.0 / self.radius)


# ------------------------------------------------------------------------------------------------
class _Tabulated(Element):
    """A planar curve r(t) = (x(t), y(t)) with a non-arc-length parameter t in [0, t_end].

    Arc length s(t) is integrated with 8-point Gauss-Legendre per panel; s(t) and its inverse t(s)
    are stored as quintic Hermite panels (value, first and second derivative exact at the nodes),
    which reproduce them to about 1e-12 m. Subclasses implement ``_r``, ``_dr``, ``_ddr`` (scalar)
    and ``_r_arr``, ``_dr_arr``, ``_ddr_arr`` (numpy), each returning (x, y) components.
    """

    t_end: float
    _may_turn_back = True          # False where the tangent stays within +-90 deg (lane changes)

    def _init_geometry(self) -> None:
        """Arc length and end pose now (8-point Gauss-Legendre on ~1 m panels); the arc-length
        tables are built on first use (``__getattr__``), so that long random paths are cheap to make."""
        t_end = self.t_end
        tg = np.linspace(0.0, t_end, 65)
        dx, dy = self._dr_arr(tg)
        sp = np.hypot(dx, dy)
        approx = float(np.trapezoid(sp, tg))
        if not np.all(sp > 1e-9 * approx / t_end):
            raise ValueError(f"{type(self).__name__}: the curve has a cusp (zero speed)")
        n = max(8, int(math.ceil(approx / 1.0)))
        object.__setattr__(self, "_length", _gl_length(self._dr_arr, t_end, n))
        ex, ey = self._r(t_end)
        d1x, d1y = self._dr(t_end)
        # the tangent angle, unwrapped along the curve (a spline span may turn by more than pi)
        grid = None
        if self._may_turn_back:
            dense = np.linspace(0.0, t_end, 513)
            dx, dy = self._dr_arr(dense)
            theta = np.unwrap(np.arctan2(dy, dx))
            if np.max(np.abs(theta)) > 0.5 * math.pi:
                grid = (dense, theta)
        object.__setattr__(self, "_theta_grid", grid)
        end_theta = self._unwrap(t_end, math.atan2(d1y, d1x))
        object.__setattr__(self, "_end_pose", (float(ex), float(ey), float(end_theta)))
        object.__setattr__(self, "_n_table", max(16, int(math.ceil(approx / _TABLE_STEP))))

    def __getattr__(self, name):
        # only called when normal lookup fails: build the lazy tables once
        if name in _LAZY_TABLES and "_length" in self.__dict__:
            for k, v in self._compute_tables().items():
                object.__setattr__(self, k, v)
            return getattr(self, name)
        raise AttributeError(f"{type(self).__name__!s} object has no attribute {name!r}")

    def _compute_tables(self) -> dict:
        """Arc-length tables (returned as a dict of private attributes; elements are frozen)."""
        t_end = self.t_end
        n = self._n_table
        length = self._length
        # s(t) on a uniform t grid
        t = np.linspace(0.0, t_end, n + 1)
        half = 0.5 * (t[1] - t[0])
        mid = 0.5 * (t[:-1] + t[1:])
        q = mid[:, None] + half * _GL_X[None, :]
        qx, qy = self._dr_arr(q)
        seg = half * np.sum(_GL_W[None, :] * np.hypot(qx, qy), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        s[-1] = length                              # agrees to ~1e-13; make the ends exact
        d1x, d1y = self._dr_arr(t)
        d2x, d2y = self._ddr_arr(t)
        sp = np.hypot(d1x, d1y)
        sdd = (d1x * d2x + d1y * d2y) / sp
        s_panels = _quintic_panels(s, sp, sdd, t[1] - t[0])
        s_inv_h = n / t_end
        # t(s) on a uniform s grid: Newton on s(t) = s_j from linear interpolation
        sj = np.linspace(0.0, length, n + 1)
        tj = np.interp(sj, s, t)
        for _ in range(4):
            sj_now = _eval_panels_arr(s_panels, s_inv_h, tj, n)
            dx, dy = self._dr_arr(tj)
            tj = np.clip(tj - (sj_now - sj) / np.hypot(dx, dy), 0.0, t_end)
        tj[0], tj[-1] = 0.0, t_end
        d1x, d1y = self._dr_arr(tj)
        d2x, d2y = self._ddr_arr(tj)
        sp2 = d1x * d1x + d1y * d1y
        tds = 1.0 / np.sqrt(sp2)
        tdds = -(d1x * d2x + d1y * d2y) / (sp2 * sp2)
        t_panels = _quintic_panels(tj, tds, tdds, length / n)
        return {"_s_panels": s_panels, "_s_inv_h": s_inv_h, "_t_panels": t_panels,
                "_t_inv_h": n / length, "_n": n,
                "_t_list": [tuple(row) for row in t_panels.tolist()],
                "_s_list": [tuple(row) for row in s_panels.tolist()]}

    # arc length <-> parameter ------------------------------------------------------------------
    def _t_of_u(self, u: float) -> float:
        if u <= 0.0:
            return 0.0
        if u >= self._length:
            return self.t_end
        w = u * self._t_inv_h
        i = int(w)
        if i >= self._n:
            i = self._n - 1
        w -= i
        c0, c1, c2, c3, c4, c5 = self._t_list[i]
        return c0 + w * (c1 + w * (c2 + w * (c3 + w * (c4 + w * c5))))

    def _u_of_t(self, t: float) -> float:
        if t <= 0.0:
            return 0.0
        if t >= self.t_end:
            return self._length
        w = t * self._s_inv_h
        i = int(w)
        if i >= self._n:
            i = self._n - 1
        w -= i
        c0, c1, c2, c3, c4, c5 = self._s_list[i]
        return c0 + w * (c1 + w * (c2 + w * (c3 + w * (c4 + w * c5))))

    def t_of_u(self, u) -> np.ndarray:
        """Curve parameter t at arc lengths u (vectorised, clamped to the element)."""
        return _eval_panels_arr(self._t_panels, self._t_inv_h, self._clamp(u), self._n)

    def u_of_t(self, t) -> np.ndarray:
        """Arc length u (m) at curve parameters t (vectorised, clamped)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.t_end)
        return _eval_panels_arr(self._s_panels, self._s_inv_h, t, self._n)

    @property
    def arc_length(self) -> float:
        return self._length

    @property
    def end_pose(self) -> Tuple[float, float, float]:
        return self._end_pose

    # scalar evaluations ---------------------------------------------------------------------------
    def _xy(self, u):
        return self._r(self._t_of_u(u))

    def _unwrap(self, t, angle):
        """``angle`` (from atan2) + 2 pi k nearest to the unwrapped tangent angle at parameter t."""
        grid = self._theta_grid
        if grid is None:
            return angle
        ref = np.interp(t, grid[0], grid[1])
        return angle + 2.0 * math.pi * np.round((ref - angle) / (2.0 * math.pi))

    def _theta(self, u):
        t = self._t_of_u(u)
        dx, dy = self._dr(t)
        return float(self._unwrap(t, math.atan2(dy, dx)))

    def _kappa(self, u):
        t = self._t_of_u(u)
        dx, dy = self._dr(t)
        ddx, ddy = self._ddr(t)
        return (dx * ddy - dy * ddx) / (dx * dx + dy * dy) ** 1.5

    def _nearest(self, px, py, ua, ub, seed):
        """Nearest point on [ua, ub]: g(t) = (r(t) - p) . r'(t) is evaluated at the ends of pieces
        of <= 1 m; a bracketed Newton iteration runs in each piece where g changes from - to +
        (a local minimum); the interval's ends count where g points outwards."""
        n_piece = max(1, int(math.ceil((ub - ua) / 1.0)))
        step = (ub - ua) / n_piece
        us = [ua + k * step for k in range(n_piece)] + [ub]
        ts = [self._t_of_u(u) for u in us]
        gs = [self._g(px, py, t) for t in ts]
        best_u, best_d2 = ua, math.inf
        if gs[0] >= 0.0:
            best_u, best_d2 = ua, self._d2t(px, py, ts[0])
        if gs[-1] <= 0.0:
            d2 = self._d2t(px, py, ts[-1])
            if d2 < best_d2:
                best_u, best_d2 = ub, d2
        for k in range(n_piece):
            if gs[k] < 0.0 < gs[k + 1]:
                u, d2 = self._newton(px, py, ts[k], ts[k + 1], seed if us[k] < seed < us[k + 1] else None)
                if d2 < best_d2:
                    best_u, best_d2 = u, d2
        return best_u, best_d2

    def _g(self, px, py, t):
        x, y = self._r(t)
        dx, dy = self._dr(t)
        return (x - px) * dx + (y - py) * dy

    def _d2t(self, px, py, t):
        x, y = self._r(t)
        return (x - px) ** 2 + (y - py) ** 2

    def _newton(self, px, py, lo, hi, seed):
        """Root of g in (lo, hi) with g(lo) < 0 < g(hi): Newton, bisection where it leaves the bracket."""
        t = self._t_of_u(seed) if seed is not None else 0.5 * (lo + hi)
        tol = 1e-14 * max(1.0, self.t_end)
        for _ in range(60):
            x, y = self._r(t)
            dx, dy = self._dr(t)
            ddx, ddy = self._ddr(t)
            ex, ey = x - px, y - py
            g = ex * dx + ey * dy
            if g < 0.0:
                lo = t
            else:
                hi = t
            gp = dx * dx + dy * dy + ex * ddx + ey * ddy
            if gp > 0.0:
                step = g / gp
                if abs(step) <= tol:            # converged (tested before the bracket: the last
                    t -= step                   # step may touch the bracket's end)
                    break
                tn = t - step
                if not (lo < tn < hi):
                    tn = 0.5 * (lo + hi)
            else:
                tn = 0.5 * (lo + hi)
            if abs(tn - t) <= tol:
                t = tn
                break
            t = tn
        return self._u_of_t(t), self._d2t(px, py, t)

    # vectorised evaluations -----------------------------------------------------------------------
    def local_position(self, u):
        x, y = self._r_arr(self.t_of_u(u))
        return np.stack([x, y], axis=-1)

    def local_heading(self, u):
        t = self.t_of_u(u)
        dx, dy = self._dr_arr(t)
        return self._unwrap(t, np.arctan2(dy, dx))

    def local_curvature(self, u):
        t = self.t_of_u(u)
        dx, dy = self._dr_arr(t)
        ddx, ddy = self._ddr_arr(t)
        return (dx * ddy - dy * ddx) / (dx * dx + dy * dy) ** 1.5


_LAZY_TABLES = frozenset({"_s_panels", "_s_inv_h", "_t_panels", "_t_inv_h", "_n", "_t_list", "_s_list"})


def _gl_length(speed_xy, t_end: float, n: int) -> float:
    """Arc length: integral over [0, t_end] of |r'(t)| with n panels of 8-point Gauss-Legendre."""
    t = np.linspace(0.0, t_end, n + 1)
    half = 0.5 * (t[1] - t[0])
    q = (0.5 * (t[:-1] + t[1:]))[:, None] + half * _GL_X[None, :]
    qx, qy = speed_xy(q)
    return float(half * np.sum(_GL_W[None, :] * np.hypot(qx, qy)))


def _quintic_panels(f, df, ddf, h) -> np.ndarray:
    """Per-panel coefficients c0..c5 in w = (x - x_i) / h of the quintic Hermite interpolant."""
    c0, c1, c2 = f[:-1], h * df[:-1], 0.5 * h * h * ddf[:-1]
    a = f[1:] - (c0 + c1 + c2)
    b = h * df[1:] - (c1 + 2.0 * c2)
    c = h * h * ddf[1:] - 2.0 * c2
    c3 = 10.0 * a - 4.0 * b + 0.5 * c
    c4 = -15.0 * a + 7.0 * b - c
    c5 = 6.0 * a - 3.0 * b + 0.5 * c
    return np.stack([c0, c1, c2, c3, c4, c5], axis=-1)


def _eval_panels_arr(panels: np.ndarray, inv_h: float, x: np.ndarray, n: int) -> np.ndarray:
    w = np.asarray(x, dtype=float) * inv_h
    i = np.clip(w.astype(np.int64), 0, n - 1)
    w = w - i
    c = panels[i]
    return c[..., 0] + w * (c[..., 1] + w * (c[..., 2] + w * (c[..., 3] + w * (c[..., 4] + w * c[..., 5]))))


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LaneChange(_Tabulated):
    """Degree-5 polynomial lane change (paper: polynomial element, L_P and W_P).

    In the element frame ``y(x) = width * (10 q^3 - 15 q^4 + 6 q^5)`` with ``q = x / length`` for
    ``0 <= x <= length``: a lateral offset of ``width`` m (signed: positive to the left) over
    ``length`` m along x, with zero slope and zero curvature at both ends. Its arc length
    ``arc_length`` is longer than ``length``.
    """

    length: float
    width: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", _check_positive("LaneChange", "length", self.length))
        object.__setattr__(self, "width", _check_finite("LaneChange", "width", self.width))
        L, W = self.length, self.width
        object.__setattr__(self, "_may_turn_back", False)      # y(x): |heading| < 90 deg
        # y = a3 x^3 + a4 x^4 + a5 x^5
        object.__setattr__(self, "_a", (10.0 * W / L ** 3, -15.0 * W / L ** 4, 6.0 * W / L ** 5))
        object.__setattr__(self, "t_end", L)
        self._init_geometry()

    @property
    def max_curvature(self) -> float:
        """max |curvature| (1/m) over the element (dense sampling refined by golden section)."""
        L = self.length

        def kappa(x):
            _, dy = self._dr(x)
            _, ddy = self._ddr(x)
            return abs(ddy) / (1.0 + dy * dy) ** 1.5

        x = np.linspace(0.0, 0.5 * L, 401)          # symmetric about the middle
        _, dy = self._dr_arr(x)
        _, ddy = self._ddr_arr(x)
        i = int(np.argmax(np.abs(ddy) / (1.0 + dy * dy) ** 1.5))
        a, b = x[max(i - 1, 0)], x[min(i + 1, len(x) - 1)]
        g = 0.5 * (math.sqrt(5.0) - 1.0)
        for _ in range(80):
            c, d = b - g * (b - a), a + g * (b - a)
            if kappa(c) >= kappa(d):
                b = d
            else:
                a = c
        return kappa(0.5 * (a + b))

    @property
    def max_slope(self) -> float:
        """max |dy/dx| = 15/8 |width| / length, at the middle."""
        return 1.875 * abs(self.width) / self.length

    def _r(self, t):
        a3, a4, a5 = self._a
        return (t, t * t * t * (a3 + t * (a4 + t * a5)))

    def _dr(self, t):
        a3, a4, a5 = self._a
        return (1.0, t * t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5)))

    def _ddr(self, t):
        a3, a4, a5 = self._a
        return (0.0, t * (6.0 * a3 + t * (12.0 * a4 + t * 20.0 * a5)))

    def _r_arr(self, t):
        a3, a4, a5 = self._a
        return (t, t * t * t * (a3 + t * (a4 + t * a5)))

    def _dr_arr(self, t):
        a3, a4, a5 = self._a
        return (np.ones_like(t), t * t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5)))

    def _ddr_arr(self, t):
        a3, a4, a5 = self._a
        return (np.zeros_like(t), t * (6.0 * a3 + t * (12.0 * a4 + t * 20.0 * a5)))


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CubicSegment(_Tabulated):
    """A parametric cubic r(t) = sum_k (x_coeffs[k], y_coeffs[k]) t^k, 0 <= t <= 1, in its element
    frame: it must start at the origin (x_coeffs[0] = y_coeffs[0] = 0) with its tangent along +x
    (y_coeffs[1] = 0 < x_coeffs[1]). Built by :meth:`Path.from_waypoints` (one per spline span)."""

    x_coeffs: Tuple[float, float, float, float]
    y_coeffs: Tuple[float, float, float, float]

    def __post_init__(self) -> None:
        for name in ("x_coeffs", "y_coeffs"):
            c = tuple(float(v) for v in getattr(self, name))
            if len(c) != 4 or not all(math.isfinite(v) for v in c):
                raise ValueError(f"CubicSegment: {name} must be 4 finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, c)
        cx, cy = self.x_coeffs, self.y_coeffs
        scale = max(abs(v) for v in cx + cy)
        if abs(cx[0]) > 1e-12 * scale or abs(cy[0]) > 1e-12 * scale:
            raise ValueError("CubicSegment: the curve must start at the origin (x_coeffs[0] = y_coeffs[0] = 0)")
        if not cx[1] > 0.0 or abs(cy[1]) > 1e-12 * cx[1]:
            raise ValueError("CubicSegment: the start tangent must point along +x "
                             "(x_coeffs[1] > 0, y_coeffs[1] = 0)")
        object.__setattr__(self, "t_end", 1.0)
        self._init_geometry()

    def _r(self, t):
        cx, cy = self.x_coeffs, self.y_coeffs
        return (cx[0] + t * (cx[1] + t * (cx[2] + t * cx[3])), cy[0] + t * (cy[1] + t * (cy[2] + t * cy[3])))

    def _dr(self, t):
        cx, cy = self.x_coeffs, self.y_coeffs
        return (cx[1] + t * (2.0 * cx[2] + t * 3.0 * cx[3]), cy[1] + t * (2.0 * cy[2] + t * 3.0 * cy[3]))

    def _ddr(self, t):
        cx, cy = self.x_coeffs, self.y_coeffs
        return (2.0 * cx[2] + 6.0 * cx[3] * t, 2.0 * cy[2] + 6.0 * cy[3] * t)

    def _r_arr(self, t):
        t = np.asarray(t, dtype=float)
        return self._r(t)

    def _dr_arr(self, t):
        t = np.asarray(t, dtype=float)
        return self._dr(t)

    def _ddr_arr(self, t):
        t = np.asarray(t, dtype=float)
        cx, cy = self.x_coeffs, self.y_coeffs
        return (2.0 * cx[2] + 6.0 * cx[3] * t, 2.0 * cy[2] + 6.0 * cy[3] * t)
