"""``whipple-rl bench`` section of the path geometry: cost of one rider's path query per control step."""
from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["run"]


def _ride(path, n_steps: int, speed: float = 5.0, dt: float = 0.05, offset: float = 0.4):
    """Rider states along ``path``: P weaves +-``offset`` m around the path at ``speed`` m/s."""
    s = np.arange(n_steps) * speed * dt + 5.0
    lat = offset * np.sin(0.7 * s)
    pos = path.position(s)
    th = path.heading(s)
    nrm = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    P = pos + lat[:, None] * nrm
    yaw = th + 0.05 * np.cos(0.7 * s)
    return P, yaw


def _time_queries(path, P, yaw, spacing: float, repeats: int, clock=time.perf_counter) -> float:
    from .preview import preview

    best = math.inf
    for _ in range(repeats):
        s = 5.0
        t0 = clock()
        for p, y in zip(P, yaw):
            s = path.project(p, s_hint=s)
            preview(path, s, p, y, spacing)
        best = min(best, (clock() - t0) / len(P))
    return best


def run(quick: bool = False, context: dict | None = None) -> dict:
    """path_query_us: one control step's ``project`` (with the last s as hint) + ``preview``
    (n = 4, spacing v * 0.4 s at 5 m/s) on a random part-4 path, microseconds (best of a few
    repeats; path_query_cpu_us: the same in process CPU time, less sensitive to a loaded machine);
    path_query_fraction = that / the simulation's control step time, if the bicycle
    section measured ``control_steps_per_s``; random_path_ms: building one random path (1000 m)."""
    from .random_paths import random_path

    rng = np.random.default_rng(12345)
    t0 = time.perf_counter()
    n_paths = 3 if quick else 10
    paths = [random_path(rng, part=4) for _ in range(n_paths)]
    random_path_ms = (time.perf_counter() - t0) / n_paths * 1e3
    n_steps = 400 if quick else 4000
    speed = 5.0
    path = paths[0]
    P, yaw = _ride(path, n_steps, speed=speed)
    P_list = [tuple(map(float, p)) for p in P]
    repeats = 2 if quick else 5
    us = _time_queries(path, P_list, yaw.tolist(), 0.4 * speed, repeats) * 1e6
    cpu_us = _time_queries(path, P_list, yaw.tolist(), 0.4 * speed, repeats, time.process_time) * 1e6
    out = {"path_query_us": us, "path_query_cpu_us": cpu_us, "random_path_ms": random_path_ms}
    if context and context.get("control_steps_per_s"):
        out["path_query_fraction"] = us * 1e-6 * float(context["control_steps_per_s"])
    return out
