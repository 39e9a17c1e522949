"""Compiled (numba) form of the windowed nearest-point search of :class:`~whipple_rl.paths.Path`.

The env asks for the nearest path point of both contact points at every control step; in python
that search (about 20 samples, then an exact refinement on the element) costs about 20 us a query,
compiled it costs about 1 us. The arithmetic is that of the python methods it mirrors
(``Path._project_local``, ``_refine_runs``, ``_nearest_on``, ``_nearest_on_open`` and the elements'
``_nearest``), term by term in the same order, so both give the same numbers
(tests/test_path_kernels.py compares them). The python code stays the reference and the fallback
(numba missing, or ``WHIPPLE_RL_NO_NUMBA=1``).

Data (built by ``Path._flat``, see there): one row per element in ``E`` (columns below), the
arc-length tables of the tabulated elements as rows of ``TP`` (t of u) and ``SP`` (u of t), the
coarse samples ``X``, ``Y`` and their per-block flags ``done``. Samples and tables are filled
lazily by python: a kernel that needs one that is missing returns a status asking for it.
"""
from __future__ import annotations

import math
import os

import numpy as np

# columns of E
K_KIND, K_S0, K_LEN, K_X0, K_Y0, K_C, K_S = 0, 1, 2, 3, 4, 5, 6
K_P = 7            # parameters: line -, arc radius, lane change a3 a4 a5, cubic x0..x3 y0..y3 (7..14)
K_TEND, K_ROW, K_N, K_TINV, K_SINV, K_READY = 15, 16, 17, 18, 19, 20
N_COLS = 21
LINE, ARC, LANE_CHANGE, CUBIC = 0, 1, 2, 3

# kernel status
OK, NOT_FOUND, NEED_BLOCK, NEED_TABLES = 0, 1, 2, 3

try:  # numba comes with shap (a dependency); without it the python search is used
    if os.environ.get("WHIPPLE_RL_NO_NUMBA", "") not in ("", "0"):
        raise ImportError("WHIPPLE_RL_NO_NUMBA is set")
    import numba
    AVAILABLE = True
except ImportError:  # pragma: no cover - numba is installed with shap
    numba = None
    AVAILABLE = False


def _jit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


@_jit
def _r(E, k, t):
    kind = E[k, K_KIND]
    if kind == LANE_CHANGE:
        a3, a4, a5 = E[k, K_P], E[k, K_P + 1], E[k, K_P + 2]
        return t, t * t * t * (a3 + t * (a4 + t * a5))
    cx0, cx1, cx2, cx3 = E[k, K_P], E[k, K_P + 1], E[k, K_P + 2], E[k, K_P + 3]
    cy0, cy1, cy2, cy3 = E[k, K_P + 4], E[k, K_P + 5], E[k, K_P + 6], E[k, K_P + 7]
    return cx0 + t * (cx1 + t * (cx2 + t * cx3)), cy0 + t * (cy1 + t * (cy2 + t * cy3))


@_jit
def _dr(E, k, t):
    kind = E[k, K_KIND]
    if kind == LANE_CHANGE:
        a3, a4, a5 = E[k, K_P], E[k, K_P + 1], E[k, K_P + 2]
        return 1.0, t * t * (3.0 * a3 + t * (4.0 * a4 + t * 5.0 * a5))
    cx1, cx2, cx3 = E[k, K_P + 1], E[k, K_P + 2], E[k, K_P + 3]
    cy1, cy2, cy3 = E[k, K_P + 5], E[k, K_P + 6], E[k, K_P + 7]
    return cx1 + t * (2.0 * cx2 + t * 3.0 * cx3), cy1 + t * (2.0 * cy2 + t * 3.0 * cy3)


@_jit
def _ddr(E, k, t):
    kind = E[k, K_KIND]
    if kind == LANE_CHANGE:
        a3, a4, a5 = E[k, K_P], E[k, K_P + 1], E[k, K_P + 2]
        return 0.0, t * (6.0 * a3 + t * (12.0 * a4 + t * 20.0 * a5))
    cx2, cx3 = E[k, K_P + 2], E[k, K_P + 3]
    cy2, cy3 = E[k, K_P + 6], E[k, K_P + 7]
    return 2.0 * cx2 + 6.0 * cx3 * t, 2.0 * cy2 + 6.0 * cy3 * t


@_jit
def _panel(P, row, n, inv_h, x):
    w = x * inv_h
    i = int(w)
    if i >= n:
        i = n - 1
    w -= i
    r = row + i
    return P[r, 0] + w * (P[r, 1] + w * (P[r, 2] + w * (P[r, 3] + w * (P[r, 4] + w * P[r, 5]))))


@_jit
def _t_of_u(E, TP, k, u):
    if u <= 0.0:
        return 0.0
    if u >= E[k, K_LEN]:
        return E[k, K_TEND]
    return _panel(TP, int(E[k, K_ROW]), int(E[k, K_N]), E[k, K_TINV], u)


@_jit
def _u_of_t(E, SP, k, t):
    if t <= 0.0:
        return 0.0
    if t >= E[k, K_TEND]:
        return E[k, K_LEN]
    return _panel(SP, int(E[k, K_ROW]), int(E[k, K_N]), E[k, K_SINV], t)


@_jit
def _g(E, k, px, py, t):
    x, y = _r(E, k, t)
    dx, dy = _dr(E, k, t)
    return (x - px) * dx + (y - py) * dy


@_jit
def _d2t(E, k, px, py, t):
    x, y = _r(E, k, t)
    return (x - px) ** 2 + (y - py) ** 2


@_jit
def _newton(E, SP, TP, k, px, py, lo, hi, seed, has_seed):
    t = _t_of_u(E, TP, k, seed) if has_seed else 0.5 * (lo + hi)
    tol = 1e-14 * max(1.0, E[k, K_TEND])
    for _ in range(60):
        x, y = _r(E, k, t)
        dx, dy = _dr(E, k, t)
        ddx, ddy = _ddr(E, k, t)
        ex, ey = x - px, y - py
        g = ex * dx + ey * dy
        if g < 0.0:
            lo = t
        else:
            hi = t
        gp = dx * dx + dy * dy + ex * ddx + ey * ddy
        if gp > 0.0:
            step = g / gp
            if abs(step) <= tol:
                t -= step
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
    return _u_of_t(E, SP, k, t), _d2t(E, k, px, py, t)


@_jit
def _tabulated_nearest(E, TP, SP, k, px, py, ua, ub, seed):
    n_piece = max(1, int(math.ceil((ub - ua) / 1.0)))
    step = (ub - ua) / n_piece
    us = np.empty(n_piece + 1)
    ts = np.empty(n_piece + 1)
    gs = np.empty(n_piece + 1)
    for i in range(n_piece):
        us[i] = ua + i * step
    us[n_piece] = ub
    for i in range(n_piece + 1):
        ts[i] = _t_of_u(E, TP, k, us[i])
        gs[i] = _g(E, k, px, py, ts[i])
    best_u, best_d2 = ua, math.inf
    if gs[0] >= 0.0:
        best_u, best_d2 = ua, _d2t(E, k, px, py, ts[0])
    if gs[n_piece] <= 0.0:
        d2 = _d2t(E, k, px, py, ts[n_piece])
        if d2 < best_d2:
            best_u, best_d2 = ub, d2
    for i in range(n_piece):
        if gs[i] < 0.0 < gs[i + 1]:
            u, d2 = _newton(E, SP, TP, k, px, py, ts[i], ts[i + 1], seed, us[i] < seed < us[i + 1])
            if d2 < best_d2:
                best_u, best_d2 = u, d2
    return best_u, best_d2


@_jit
def _arc_d2(r, px, py, u):
    th = u / r
    x, y = r * math.sin(th), r * (1.0 - math.cos(th))
    return (px - x) ** 2 + (py - y) ** 2


@_jit
def _element_nearest(E, TP, SP, k, px, py, ua, ub, seed):
    kind = E[k, K_KIND]
    if kind == LINE:
        u = ua if px < ua else (ub if px > ub else px)
        dx = px - u
        return u, dx * dx + py * py
    if kind == ARC:
        r = E[k, K_P]
        vx, vy = px, py - r
        if vx * vx + vy * vy < 1e-24:
            u = min(max(seed, ua), ub)
        else:
            sg = 1.0 if r > 0 else -1.0
            up = math.atan2(vx * sg, -vy * sg) * r
            circ = 2.0 * math.pi * abs(r)
            kk = math.ceil((ua - up) / circ)
            u = up + kk * circ
            if u > ub:
                da = _arc_d2(r, px, py, ua)
                db = _arc_d2(r, px, py, ub)
                return (ua, da) if da <= db else (ub, db)
        return u, _arc_d2(r, px, py, u)
    return _tabulated_nearest(E, TP, SP, k, px, py, ua, ub, seed)


@_jit
def _tables_missing(E, starts, sa, sb):
    """Index of a tabulated element on [sa, sb] (open arc lengths) without tables, or -1."""
    n = E.shape[0]
    k = max(np.searchsorted(starts, sa, side="right") - 1, 0)
    while k < n and starts[k] <= sb:
        if E[k, K_KIND] >= LANE_CHANGE and E[k, K_READY] == 0.0:
            return k
        k += 1
    return -1


@_jit
def _nearest_on_open(E, TP, SP, starts, px, py, sa, sb, seed):
    n = E.shape[0]
    k = max(np.searchsorted(starts, sa, side="right") - 1, 0)
    best_s, best_d2 = sa, math.inf
    while k < n and starts[k] <= sb:
        s0 = starts[k]
        ua = max(sa - s0, 0.0)
        ub = min(sb - s0, E[k, K_LEN])
        if ub >= ua:
            x0, y0, c, sn = E[k, K_X0], E[k, K_Y0], E[k, K_C], E[k, K_S]
            dx, dy = px - x0, py - y0
            u, d2 = _element_nearest(E, TP, SP, k, c * dx + sn * dy, -sn * dx + c * dy, ua, ub, seed - s0)
            if d2 < best_d2:
                best_s, best_d2 = s0 + u, d2
        k += 1
    return best_s, best_d2


@_jit
def _pieces(sa, sb, L, closed):
    """The open pieces (a, b, shift) of [sa, sb] (unwrapped on closed paths), at most 8."""
    out = np.empty((8, 3))
    m = 0
    if closed:
        k0 = math.floor(sa / L)
        while k0 * L < sb and m < 8:
            out[m, 0] = max(sa, k0 * L) - k0 * L
            out[m, 1] = min(sb, (k0 + 1) * L) - k0 * L
            out[m, 2] = k0 * L
            m += 1
            k0 += 1
    else:
        out[0, 0] = max(sa, 0.0)
        out[0, 1] = min(sb, L)
        out[0, 2] = 0.0
        m = 1
    return out[:m]


@_jit
def _project_local(E, TP, SP, starts, X, Y, done, block, h, L, closed, px, py, s_hint, window):
    """(status, s, squared distance, index): status OK, NOT_FOUND (no local minimum: the caller
    searches globally), NEED_BLOCK (index: the sample block to compute first) or NEED_TABLES
    (index: the element whose arc-length tables must be filled first)."""
    ns = X.shape[0]
    nb = done.shape[0]
    for _ in range(8):
        if closed:
            if 2.0 * window >= L:
                return NOT_FOUND, 0.0, math.inf, -1
            s_hint = s_hint % L
            lo, hi = s_hint - window, s_hint + window
        else:
            s_hint = min(max(s_hint, 0.0), L)
            lo, hi = max(s_hint - window, 0.0), min(s_hint + window, L)
        i0, i1 = math.ceil(lo / h - 1e-9), math.floor(hi / h + 1e-9)
        if closed:
            j0, j1 = i0 - 1, i1 + 1
        else:
            j0, j1 = max(i0 - 1, 0), min(i1 + 1, ns - 1)
        for b in range(j0 // block, j1 // block + 1):
            if not done[b % nb]:
                return NEED_BLOCK, 0.0, math.inf, b % nb
        m_all = math.inf
        m_in = math.inf
        cnt = j1 - j0 + 1
        d2s = np.empty(cnt)
        for jj in range(cnt):
            j = (j0 + jj) % ns if closed else j0 + jj
            d = (X[j] - px) ** 2 + (Y[j] - py) ** 2
            d2s[jj] = d
            if d < m_all:
                m_all = d
            if i0 - j0 <= jj <= i1 - j0 and d < m_in:
                m_in = d
        # Path._project_local: the minimum over the samples inside the window, if any
        m = m_in if max(i0 - j0, 0) <= min(i1 - j0, cnt - 1) else m_all
        thr = (math.sqrt(m) + 0.5 * h) ** 2 * (1.0 + 1e-12)
        # runs of consecutive candidate samples, each refined exactly (Path._refine_runs)
        half = 0.5 * h
        best_s, best_d2 = lo, math.inf
        jj = 0
        while jj < cnt:
            if not d2s[jj] <= thr:
                jj += 1
                continue
            ja = jj
            kb = jj
            while jj + 1 < cnt and d2s[jj + 1] <= thr:
                jj += 1
                if d2s[jj] < d2s[kb]:
                    kb = jj
            sa = max((j0 + ja) * h - half, lo)
            sb = min((j0 + jj) * h + half, hi)
            if sb >= sa:
                seed = (j0 + kb) * h
                pieces = _pieces(sa, sb, L, closed)
                for p in range(pieces.shape[0]):
                    need = _tables_missing(E, starts, pieces[p, 0], pieces[p, 1])
                    if need >= 0:
                        return NEED_TABLES, 0.0, math.inf, need
                r_s, r_d2 = sa, math.inf
                for p in range(pieces.shape[0]):
                    a, b, shift = pieces[p, 0], pieces[p, 1], pieces[p, 2]
                    if closed:
                        s, d2 = _nearest_on_open(E, TP, SP, starts, px, py, a, b, seed - shift)
                        if d2 < r_d2:
                            r_s, r_d2 = s % L, d2
                    else:
                        r_s, r_d2 = _nearest_on_open(E, TP, SP, starts, px, py, a, b, seed)
                if r_d2 < best_d2:
                    best_s, best_d2 = r_s, r_d2
            jj += 1
        s, d2 = best_s, best_d2
        if closed:
            s_un = s if abs(s - s_hint) <= window + 1e-9 else (s + L if s < s_hint else s - L)
        else:
            s_un = s
        at_lo = s_un <= lo + 1e-9 and (closed or lo > 0.0)
        at_hi = s_un >= hi - 1e-9 and (closed or hi < L)
        if not (at_lo or at_hi):
            return OK, s, d2, -1
        s_hint = s_un
    return NOT_FOUND, 0.0, math.inf, -1



@_jit
def _element_xy(E, TP, k, u):
    kind = E[k, K_KIND]
    if kind == LINE:
        return u, 0.0
    if kind == ARC:
        r = E[k, K_P]
        th = u / r
        return r * math.sin(th), r * (1.0 - math.cos(th))
    return _r(E, k, _t_of_u(E, TP, k, u))


@_jit
def _lateral_offsets(E, TP, starts, L, closed, end_x, end_y, end_c, end_s, s0, px, py, yaw, spacing, out):
    """``preview._lateral_offsets`` into ``out`` (n + 1,): (status, index) with status OK or
    NEED_TABLES (index: the element whose tables must be filled first; ``Path._point``)."""
    ey_x, ey_y = -math.sin(yaw), math.cos(yaw)
    n_el = E.shape[0]
    for i in range(out.shape[0]):
        s = s0 + i * spacing
        if closed:
            s = s % L
        elif s < 0.0:
            x, y = E[0, K_X0] + s * E[0, K_C], E[0, K_Y0] + s * E[0, K_S]
            out[i] = (x - px) * ey_x + (y - py) * ey_y
            continue
        elif s > L:
            d = s - L
            x, y = end_x + d * end_c, end_y + d * end_s
            out[i] = (x - px) * ey_x + (y - py) * ey_y
            continue
        k = np.searchsorted(starts, s, side="right") - 1
        if k < 0:
            k = 0
        if k >= n_el:  # pragma: no cover - starts[k] <= s <= L
            k = n_el - 1
        if E[k, K_KIND] >= LANE_CHANGE and E[k, K_READY] == 0.0:
            return NEED_TABLES, k
        c, sn = E[k, K_C], E[k, K_S]
        lx, ly = _element_xy(E, TP, k, s - starts[k])
        x, y = E[k, K_X0] + c * lx - sn * ly, E[k, K_Y0] + sn * lx + c * ly
        out[i] = (x - px) * ey_x + (y - py) * ey_y
    return OK, -1


project_local = _project_local
lateral_offsets = _lateral_offsets
