"""A path: elements chained C1-continuously in the global frame G (x, y in m, heading about z in rad).

Arc length ``s`` (m) runs from 0 at the start to ``length`` at the end.

* Open paths: ``position``/``heading``/``curvature`` extrapolate *straight along the end tangent*
  beyond the ends (``s < 0`` along the start tangent backwards, ``s > length`` along the end
  tangent, curvature 0 there), so that preview points past the end of a path are well defined.
  ``project`` only returns points of the path itself, ``0 <= s <= length``.
* Closed paths (end pose equal to the start pose, heading modulo 2 pi): ``s`` is taken modulo
  ``length`` everywhere and ``project`` returns ``0 <= s < length``.

``heading(s)`` is continuous (unwrapped) along ``0 <= s <= length``: after a full left circle it is
the start heading + 2 pi.
"""
from __future__ import annotations

import bisect
import math
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np

from .elements import CubicSegment, Element

__all__ = ["Path", "DEFAULT_WINDOW", "CLOSE_TOL"]

#: Half-width (m) of the arc-length window ``project`` searches around ``s_hint``.
DEFAULT_WINDOW = 5.0
#: Tolerances (m, rad) under which the end pose counts as the start pose (``closed``).
CLOSE_TOL = 1e-6
_SAMPLE_STEP = 0.5   # m, spacing of the coarse samples the nearest-point search starts from
_BLOCK = 64          # samples per lazily computed block


def _check_xy(name: str, value) -> Tuple[float, float]:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a point (x, y) in m, got {value!r}") from None
    if a.shape != (2,):
        raise ValueError(f"{name} must be a point (x, y) in m, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(a[0]), float(a[1])


def _is_one_point(point) -> bool:
    """True for the cheap forms of one point: an array of shape (2,) or a pair of numbers."""
    if isinstance(point, np.ndarray):
        return point.shape == (2,)
    return isinstance(point, (tuple, list)) and len(point) == 2 and isinstance(point[0], (float, int))


def _finite_xy(point) -> Tuple[float, float]:
    """(x, y) of one point in m as floats; ValueError when it is not a finite point."""
    if _is_one_point(point):
        px, py = float(point[0]), float(point[1])
    else:
        px, py = _check_xy("point", point)
    if not (math.isfinite(px) and math.isfinite(py)):
        raise ValueError(f"point must be finite, got {point!r}")
    return px, py


def _check_float(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Path:
    """A chain of :mod:`~whipple_rl.paths.elements` in the global frame (build it with
    :meth:`from_elements` or :meth:`from_waypoints`).

    Attributes: ``elements`` (tuple), ``length`` (m), ``closed`` (bool), ``start`` ((2,) m),
    ``start_heading`` (rad), ``element_starts`` ((n,) arc length of each element's start, m).
    """

    def __init__(self, elements: Sequence[Element], start=(0.0, 0.0), heading: float = 0.0,
                 closed: Optional[bool] = None):
        elements = tuple(elements)
        if len(elements) == 0:
            raise ValueError("elements must contain at least one path element")
        for i, e in enumerate(elements):
            if not isinstance(e, Element):
                raise ValueError(f"elements[{i}] must be a path element (Line, Arc, LaneChange, ...), got {e!r}")
        x, y = _check_xy("start", start)
        th = _check_float("heading", heading)
        self.elements: Tuple[Element, ...] = elements
        self.start = np.array([x, y])
        self.start_heading = th
        poses = []
        starts = []
        s = 0.0
        for e in elements:
            c, sn = math.cos(th), math.sin(th)
            poses.append((x, y, c, sn, th))
            starts.append(s)
            ex, ey, eth = e.end_pose
            x, y = x + c * ex - sn * ey, y + sn * ex + c * ey
            th = th + eth
            s += e.arc_length
        self.length = float(s)
        self.end = np.array([x, y])
        self.end_heading = th
        self._poses = poses
        self._starts = starts                    # python list for bisect
        self.element_starts = np.array(starts)
        gap = math.hypot(x - self.start[0], y - self.start[1])
        dth = abs(_wrap_pi(th - self.start_heading))
        is_closed = gap <= CLOSE_TOL and dth <= CLOSE_TOL
        if closed is None:
            closed = is_closed
        elif closed and not is_closed:
            raise ValueError(f"closed=True but the path does not return to its start pose "
                             f"(position gap {gap:.3g} m, heading gap {dth:.3g} rad)")
        self.closed = bool(closed)
        self._build_samples()

    # -- constructors ------------------------------------------------------------------------------
    @classmethod
    def from_elements(cls, elements: Iterable[Element], start=(0.0, 0.0), heading: float = 0.0,
                      closed: Optional[bool] = None) -> "Path":
        """Chain ``elements`` starting at ``start`` (m, frame G) with tangent angle ``heading`` (rad).

        ``closed=None`` detects closure (end pose = start pose within 1e-6 m / rad); ``True``
        insists on it (ValueError otherwise); ``False`` treats the path as open.
        """
        return cls(tuple(elements), start=start, heading=heading, closed=closed)

    @classmethod
    def from_waypoints(cls, xy, closed: bool = False) -> "Path":
        """A smooth path through the points ``xy`` ((n, 2), m, n >= 2): a C2 cubic spline with
        chord-length parameter (natural ends; periodic if ``closed``), one :class:`CubicSegment`
        per span. The path passes through every waypoint; its start heading is the spline's tangent
        there. With ``closed=True`` the path returns to the first point (a repeated last point is
        dropped). Consecutive duplicate points raise ValueError.
        """
        try:
            pts = np.asarray(xy, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"xy must be an array of points (n, 2), got {xy!r}") from None
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"xy must have shape (n, 2), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("xy must be finite (found NaN or inf)")
        if closed and len(pts) >= 2 and np.allclose(pts[0], pts[-1], rtol=0.0, atol=1e-12):
            pts = pts[:-1]
        if len(pts) < (3 if closed else 2):
            raise ValueError(f"xy needs at least {3 if closed else 2} waypoints, got {len(pts)}")
        ring = np.vstack([pts, pts[:1]]) if closed else pts
        chord = np.hypot(*np.diff(ring, axis=0).T)
        scale = float(np.max(np.abs(pts)) + 1.0)
        bad = np.flatnonzero(chord <= 1e-9 * scale)
        if bad.size:
            raise ValueError(f"xy has duplicate consecutive waypoints (points {bad[0]} and {(bad[0] + 1) % len(pts)})")
        m = _spline_second_derivatives(ring, chord, closed)
        elements = []
        start = ring[0]
        heading = None
        for i in range(len(chord)):
            h = chord[i]
            p0, p1 = ring[i], ring[i + 1]
            m0, m1 = m[i], m[i + 1]
            # r(tau) on [0, h], written in t = tau / h in [0, 1]
            d1 = (p1 - p0) - h * h * (2.0 * m0 + m1) / 6.0          # h * r'(0)
            c2 = 0.5 * h * h * m0
            c3 = h * h * (m1 - m0) / 6.0
            th = math.atan2(d1[1], d1[0])
            if heading is None:
                heading = th
            c, s = math.cos(th), math.sin(th)
            rot = lambda v: (c * v[0] + s * v[1], -s * v[0] + c * v[1])  # noqa: E731
            (x1, _), (x2, y2), (x3, y3) = rot(d1), rot(c2), rot(c3)
            elements.append(CubicSegment((0.0, x1, x2, x3), (0.0, 0.0, y2, y3)))
        return cls(elements, start=start, heading=heading, closed=True if closed else False)

    def extended(self, elements: Iterable[Element]) -> "Path":
        """A new open path: this path's elements followed by ``elements`` (same start pose).
        Element objects are shared, so their arc-length tables are not rebuilt."""
        if self.closed:
            raise ValueError("elements cannot be appended to a closed path")
        return Path(self.elements + tuple(elements), start=self.start, heading=self.start_heading,
                    closed=False)

    # -- element lookup ------------------------------------------------------------------------------
    def _wrap(self, s: float) -> float:
        return s % self.length if self.closed else s

    def element_at(self, s: float) -> Tuple[int, float]:
        """(index of the element, arc length within it in m) at path arc length ``s``."""
        s = self._wrap(float(s))
        k = bisect.bisect_right(self._starts, s) - 1
        k = min(max(k, 0), len(self.elements) - 1)
        return k, s - self._starts[k]

    def _point(self, s: float) -> Tuple[float, float]:
        """Scalar position (x, y) at ``s`` (python floats; extrapolates open paths)."""
        if self.closed:
            s = s % self.length
        elif s < 0.0:
            x0, y0, c, sn, _ = self._poses[0]
            return x0 + s * c, y0 + s * sn
        elif s > self.length:
            d = s - self.length
            c, sn = math.cos(self.end_heading), math.sin(self.end_heading)
            return self.end[0] + d * c, self.end[1] + d * sn
        k = bisect.bisect_right(self._starts, s) - 1
        if k < 0:
            k = 0
        x0, y0, c, sn, _ = self._poses[k]
        lx, ly = self.elements[k]._xy(s - self._starts[k])
        return x0 + c * lx - sn * ly, y0 + sn * lx + c * ly

    # -- vectorised queries ------------------------------------------------------------------------
    def _split(self, s) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(s, dtype=float)
        if not np.all(np.isfinite(s)):
            raise ValueError("s must be finite (found NaN or inf)")
        if self.closed:
            s = np.mod(s, self.length)
        k = np.clip(np.searchsorted(self.element_starts, s, side="right") - 1, 0, len(self.elements) - 1)
        u = s - self.element_starts[k]
        before = (s < 0.0) if not self.closed else np.zeros(s.shape, bool)
        after = (s > self.length) if not self.closed else np.zeros(s.shape, bool)
        return s, k, u, before | after

    def position(self, s) -> np.ndarray:
        """Position (..., 2) in G (m) at arc length(s) ``s`` (m)."""
        if np.ndim(s) == 0:
            s = _check_float("s", s)
            return np.array(self._point(s))
        s, k, u, ext = self._split(s)
        out = np.empty(s.shape + (2,))
        for i in np.unique(k):
            sel = k == i
            x0, y0, c, sn, _ = self._poses[i]
            loc = self.elements[i].local_position(u[sel])
            out[sel, 0] = x0 + c * loc[..., 0] - sn * loc[..., 1]
            out[sel, 1] = y0 + sn * loc[..., 0] + c * loc[..., 1]
        if np.any(ext):
            lo = s < 0.0
            hi = s > self.length
            t0 = np.array([math.cos(self.start_heading), math.sin(self.start_heading)])
            t1 = np.array([math.cos(self.end_heading), math.sin(self.end_heading)])
            out[lo] = self.start + s[lo, None] * t0
            out[hi] = self.end + (s[hi, None] - self.length) * t1
        return out

    def heading(self, s):
        """Tangent angle (rad, unwrapped along the path) at ``s``."""
        scalar = np.ndim(s) == 0
        s, k, u, ext = self._split(s)
        out = np.empty(s.shape)
        for i in np.unique(k):
            sel = k == i
            out[sel] = self._poses[i][4] + self.elements[i].local_heading(u[sel])
        if np.any(ext):
            out[s < 0.0] = self.start_heading
            out[s > self.length] = self.end_heading
        return float(out) if scalar else out

    def tangent(self, s) -> np.ndarray:
        """Unit tangent (..., 2) at ``s``."""
        th = np.asarray(self.heading(s))
        return np.stack([np.cos(th), np.sin(th)], axis=-1)

    def curvature(self, s):
        """Signed curvature (1/m, positive turning left) at ``s``; 0 on the straight extrapolation.
        At a joint the value of the element that starts there."""
        scalar = np.ndim(s) == 0
        s, k, u, ext = self._split(s)
        out = np.empty(s.shape)
        for i in np.unique(k):
            sel = k == i
            out[sel] = self.elements[i].local_curvature(u[sel])
        if np.any(ext):
            out[ext] = 0.0
        return float(out) if scalar else out

    def sample(self, ds: float = 0.5, return_s: bool = False):
        """Points (n, 2) every ``ds`` m or less from start to end (both included), for plotting;
        with ``return_s`` also their arc lengths: ``(s, xy)``."""
        ds = _check_float("ds", ds)
        if ds <= 0.0:
            raise ValueError(f"ds must be > 0, got {ds!r}")
        n = max(2, int(math.ceil(self.length / ds)) + 1)
        s = np.linspace(0.0, self.length, n)
        # include the element joints exactly
        s = np.unique(np.concatenate([s, self.element_starts]))
        xy = self.position(s)
        return (s, xy) if return_s else xy

    # -- nearest point -------------------------------------------------------------------------------
    def _build_samples(self) -> None:
        """Coarse samples every ~0.5 m (s_k = k h) for the nearest-point search, computed lazily in
        blocks so that building a long path stays cheap."""
        n = max(2, int(math.ceil(self.length / _SAMPLE_STEP)))
        self._h = self.length / n
        self._ns = n if self.closed else n + 1
        self._nblocks = -(-self._ns // _BLOCK)
        self._block_done = bytearray(self._nblocks)
        self._sx_list = [0.0] * self._ns
        self._sy_list = [0.0] * self._ns
        self._sx = self._sy = None            # numpy copies once all blocks are done
        self._ends = None                     # element end points, for the global search

    def _ensure_block(self, b: int) -> None:
        i0 = b * _BLOCK
        i1 = min(i0 + _BLOCK, self._ns)
        s = np.minimum(np.arange(i0, i1) * self._h, self.length)
        xy = self.position(s)
        self._sx_list[i0:i1] = xy[:, 0].tolist()
        self._sy_list[i0:i1] = xy[:, 1].tolist()
        self._block_done[b] = 1

    def _ensure_range(self, i0: int, i1: int) -> None:
        done = self._block_done
        nb = self._nblocks
        for b in range(i0 // _BLOCK, i1 // _BLOCK + 1):
            b %= nb
            if not done[b]:
                self._ensure_block(b)

    def _all_samples(self):
        if self._sx is None:
            for b in range(self._nblocks):
                if not self._block_done[b]:
                    self._ensure_block(b)
            self._sx = np.array(self._sx_list)
            self._sy = np.array(self._sy_list)
        return self._sx, self._sy

    def _nearest_on(self, px: float, py: float, sa: float, sb: float, seed: float) -> Tuple[float, float]:
        """Nearest path point to (px, py) among ``sa <= s <= sb`` (unwrapped s for closed paths):
        returns (s, squared distance)."""
        if self.closed:
            L = self.length
            best = (sa, math.inf)
            k0 = math.floor(sa / L)
            while k0 * L < sb:
                a = max(sa, k0 * L) - k0 * L
                b = min(sb, (k0 + 1) * L) - k0 * L
                s, d2 = self._nearest_on_open(px, py, a, b, seed - k0 * L)
                if d2 < best[1]:
                    best = (s % L, d2)
                k0 += 1
            return best
        return self._nearest_on_open(px, py, max(sa, 0.0), min(sb, self.length), seed)

    def _nearest_on_open(self, px, py, sa, sb, seed):
        starts = self._starts
        k = max(bisect.bisect_right(starts, sa) - 1, 0)
        best_s, best_d2 = sa, math.inf
        n = len(self.elements)
        while k < n and starts[k] <= sb:
            e = self.elements[k]
            s0 = starts[k]
            ua = max(sa - s0, 0.0)
            ub = min(sb - s0, e.arc_length)
            if ub >= ua:
                x0, y0, c, sn, _ = self._poses[k]
                dx, dy = px - x0, py - y0
                u, d2 = e._nearest(c * dx + sn * dy, -sn * dx + c * dy, ua, ub, seed - s0)
                if d2 < best_d2:
                    best_s, best_d2 = s0 + u, d2
            k += 1
        return best_s, best_d2

    def _refine_runs(self, px, py, idx: Sequence[int], d2s: Sequence[float], lo: float, hi: float
                     ) -> Tuple[float, float]:
        """Refine around the candidate sample indices ``idx`` (sorted, unwrapped; ``d2s`` their
        squared distances): each contiguous run of indices i..j is searched exactly on
        [(i - 1/2) h, (j + 1/2) h] clipped to [lo, hi]."""
        half = 0.5 * self._h
        h = self._h
        best = (lo, math.inf)
        i = 0
        n = len(idx)
        while i < n:
            j = i
            k_best = i
            while j + 1 < n and idx[j + 1] == idx[j] + 1:
                j += 1
                if d2s[j] < d2s[k_best]:
                    k_best = j
            sa = max(idx[i] * h - half, lo)
            sb = min(idx[j] * h + half, hi)
            if sb >= sa:
                r = self._nearest_on(px, py, sa, sb, idx[k_best] * h)
                if r[1] < best[1]:
                    best = r
            i = j + 1
        return best

    def _candidate_samples(self, px: float, py: float) -> np.ndarray:
        """Indices of the samples on (or next to) the elements that can hold the nearest point.

        A point of an element of arc length l with ends A, B is at least (|q-A| + |q-B| - l) / 2
        from q (triangle inequality), and the element ends are path points: elements whose bound
        exceeds the nearest end's distance are skipped, so that a global search near the start of
        a long fresh path does not compute all its samples (nor build all its tables)."""
        if self._ends is None:
            xy = np.array([(p[0], p[1]) for p in self._poses] + [tuple(self.end)])
            self._ends = (xy[:-1], xy[1:], np.array([e.arc_length for e in self.elements]))
        A, B, ell = self._ends
        dA = np.hypot(A[:, 0] - px, A[:, 1] - py)
        dB = np.hypot(B[:, 0] - px, B[:, 1] - py)
        ub = min(float(dA.min()), float(dB.min()))
        keep = np.flatnonzero(0.5 * (dA + dB - ell) <= ub + 1e-9)
        h = self._h
        lo = np.floor(self.element_starts[keep] / h).astype(np.int64) - 1
        hi = np.ceil((self.element_starts[keep] + ell[keep]) / h).astype(np.int64) + 1
        if self.closed:
            idx = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in zip(lo, hi)]) % self._ns)
        else:
            idx = np.unique(np.clip(np.concatenate([np.arange(a, b + 1) for a, b in zip(lo, hi)]),
                                    0, self._ns - 1))
        return idx

    def _project_global(self, px: float, py: float) -> Tuple[float, float]:
        cand = self._candidate_samples(px, py)
        if len(cand) > self._ns // 2:
            sx, sy = self._all_samples()
            sx, sy = sx[cand], sy[cand]
        else:
            done = self._block_done
            for b in np.unique(cand // _BLOCK).tolist():
                if not done[b]:
                    self._ensure_block(b)
            X, Y = self._sx_list, self._sy_list
            cl = cand.tolist()
            sx = np.array([X[i] for i in cl])
            sy = np.array([Y[i] for i in cl])
        d2 = (sx - px) ** 2 + (sy - py) ** 2
        m = float(np.min(d2))
        thr = (math.sqrt(m) + 0.5 * self._h) ** 2 * (1.0 + 1e-12)
        sel = np.flatnonzero(d2 <= thr)
        idx = cand[sel]
        d2 = d2[sel]
        lo, hi = (-self.length, 2.0 * self.length) if self.closed else (0.0, self.length)
        s, d2b = self._refine_runs(px, py, idx.tolist(), d2.tolist(), lo, hi)
        if self.closed and s >= self.length:
            s -= self.length
        return s, d2b

    def project(self, point, s_hint: Optional[float] = None, window: float = DEFAULT_WINDOW) -> float:
        """Arc length ``s`` (m) of the path point nearest to ``point`` ((2,) in G, m).

        Without ``s_hint``: the global nearest point. With ``s_hint`` (e.g. the rider's last ``s``):
        the nearest point with ``|s - s_hint| <= window`` (cyclic on closed paths), so a full circle
        or a self-crossing path never snaps to another branch. If that point lies on the window's
        edge, the window follows it (the rider moved more than ``window``); if it is farther than
        ``window`` m from ``point``, the global nearest point is returned instead.
        ``point`` may also be (n, 2) (then ``s_hint`` is None or (n,)): returns (n,) arc lengths.
        """
        if not _is_one_point(point):
            p = np.asarray(point, dtype=float) if not isinstance(point, (str, bytes)) else None
            if p is not None and p.ndim == 2 and p.shape[1] == 2:
                hints = [None] * len(p) if s_hint is None else np.broadcast_to(np.asarray(s_hint, float), (len(p),))
                return np.array([self.project(q, h, window) for q, h in zip(p, hints)])
        return self._nearest_point(*_finite_xy(point), s_hint, window)[0]

    def nearest(self, point, s_hint: Optional[float] = None, window: float = DEFAULT_WINDOW) -> Tuple[float, float]:
        """(s, distance): :meth:`project` of one point ((2,) in G, m) and its distance (m) to the path
        point at ``s``, from one search (the env's per-step query)."""
        s, d2 = self._nearest_point(*_finite_xy(point), s_hint, window)
        return s, math.sqrt(d2)

    def _nearest_point(self, px: float, py: float, s_hint, window) -> Tuple[float, float]:
        if s_hint is None:
            return self._project_global(px, py)
        s_hint = _check_float("s_hint", s_hint)
        if window is not DEFAULT_WINDOW:
            window = _check_float("window", window)
            if window <= 0.0:
                raise ValueError(f"window must be > 0 m, got {window!r}")
        s, d2 = self._project_local(px, py, s_hint, window)
        if s is None or d2 > window * window:
            return self._project_global(px, py)
        return s, d2

    def _project_local(self, px: float, py: float, s_hint: float, window: float):
        h = self._h
        L = self.length
        X, Y = self._sx_list, self._sy_list
        ns = self._ns
        closed = self.closed
        for _ in range(8):
            if closed:
                if 2.0 * window >= L:
                    return self._project_global(px, py)
                s_hint = s_hint % L
                lo, hi = s_hint - window, s_hint + window
            else:
                s_hint = min(max(s_hint, 0.0), L)
                lo, hi = max(s_hint - window, 0.0), min(s_hint + window, L)
            # samples inside the window: i0..i1; one more on each side can hold the sample nearest
            # to a minimum close to the window's edge
            i0, i1 = math.ceil(lo / h - 1e-9), math.floor(hi / h + 1e-9)
            if closed:
                j0, j1 = i0 - 1, i1 + 1
                self._ensure_range(j0, j1)
                d2s = [(X[j % ns] - px) ** 2 + (Y[j % ns] - py) ** 2 for j in range(j0, j1 + 1)]
            else:
                j0, j1 = max(i0 - 1, 0), min(i1 + 1, ns - 1)
                self._ensure_range(j0, j1)
                d2s = [(x - px) ** 2 + (y - py) ** 2 for x, y in zip(X[j0:j1 + 1], Y[j0:j1 + 1])]
            inner = d2s[i0 - j0:i1 - j0 + 1]
            m = min(inner) if inner else min(d2s)
            thr = (math.sqrt(m) + 0.5 * h) ** 2 * (1.0 + 1e-12)
            idx = []
            dd = []
            for k, d in enumerate(d2s):
                if d <= thr:
                    idx.append(j0 + k)
                    dd.append(d)
            s, d2 = self._refine_runs(px, py, idx, dd, lo, hi)
            if closed:
                s_un = s if abs(s - s_hint) <= window + 1e-9 else (s + L if s < s_hint else s - L)
            else:
                s_un = s
            at_lo = s_un <= lo + 1e-9 and (closed or lo > 0.0)
            at_hi = s_un >= hi - 1e-9 and (closed or hi < L)
            if not (at_lo or at_hi):
                return s, d2
            s_hint = s_un
        return None, math.inf

    def distance(self, point, s_hint: Optional[float] = None, window: float = DEFAULT_WINDOW) -> float:
        """Distance (m) from ``point`` to its nearest path point (see :meth:`project`)."""
        s = self.project(point, s_hint, window)
        x, y = self._point(s)
        return math.hypot(float(point[0]) - x, float(point[1]) - y)

    def __repr__(self) -> str:
        return (f"Path({len(self.elements)} elements, length={self.length:.3f} m, "
                f"closed={self.closed})")


def _spline_second_derivatives(ring: np.ndarray, h: np.ndarray, closed: bool) -> np.ndarray:
    """Second derivatives M_i (per point, both coordinates) of the C2 cubic spline through ``ring``
    with knot spacings ``h`` (natural ends, or periodic if ``closed``; ring[-1] == ring[0] then)."""
    n = len(h)                       # spans
    d = np.diff(ring, axis=0) / h[:, None]
    if not closed:
        m = np.zeros((n + 1, 2))
        if n < 2:
            return m
        # interior equations i = 1..n-1: h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 (d[i] - d[i-1])
        a = h[:-1].copy()
        b = 2.0 * (h[:-1] + h[1:])
        c = h[1:].copy()
        r = 6.0 * (d[1:] - d[:-1])
        m[1:-1] = _thomas(a, b, c, r)
        return m
    # periodic: unknowns M_0..M_{n-1}, M_n = M_0
    a = np.roll(h, 1)                 # h[i-1]
    b = 2.0 * (a + h)
    c = h.copy()
    r = 6.0 * (d - np.roll(d, 1, axis=0))
    mm = _cyclic_thomas(a, b, c, r)
    return np.vstack([mm, mm[:1]])


def _thomas(a, b, c, r):
    """Solve the tridiagonal system a[i] x[i-1] + b[i] x[i] + c[i] x[i+1] = r[i] (a[0], c[-1] unused)."""
    n = len(b)
    cp = np.empty(n)
    rp = np.empty_like(r)
    cp[0] = c[0] / b[0]
    rp[0] = r[0] / b[0]
    for i in range(1, n):
        den = b[i] - a[i] * cp[i - 1]
        cp[i] = c[i] / den
        rp[i] = (r[i] - a[i] * rp[i - 1]) / den
    x = np.empty_like(r)
    x[-1] = rp[-1]
    for i in range(n - 2, -1, -1):
        x[i] = rp[i] - cp[i] * x[i + 1]
    return x


def _cyclic_thomas(a, b, c, r):
    """Cyclic tridiagonal solve (Sherman-Morrison); a[0] couples x[-1], c[-1] couples x[0]."""
    n = len(b)
    if n == 3:  # small: dense
        A = np.zeros((3, 3))
        for i in range(3):
            A[i, i] += b[i]
            A[i, (i - 1) % 3] += a[i]
            A[i, (i + 1) % 3] += c[i]
        return np.linalg.solve(A, r)
    gamma = -b[0]
    bb = b.copy()
    bb[0] -= gamma
    bb[-1] -= a[0] * c[-1] / gamma
    x = _thomas(a, bb, c, r)
    u = np.zeros(n)
    u[0] = gamma
    u[-1] = c[-1]
    z = _thomas(a, bb, c, u[:, None])[:, 0]
    fact = (x[0] + a[0] * x[-1] / gamma) / (1.0 + z[0] + a[0] * z[-1] / gamma)
    return x - fact[None, :] * z[:, None] if x.ndim == 2 else x - fact * z
