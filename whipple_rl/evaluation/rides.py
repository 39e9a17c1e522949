"""One evaluation ride: a policy steers the bicycle along a path at a constant speed.

The ride starts at the path's start (s = 0) in the reference configuration (upright, straight,
wheel angles and rates 0; paper section 5.3.2) and is never truncated by the training episode
clock. With ``duration=None`` it lasts until the rear contact point P is back at the start of a
closed path (P_P0 has gone once around) or at the end of an open one.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from whipple_rl.evaluation.metrics import check_speed, distance_metrics

#: index of the coordinates in q (docs/dev/contracts.md)
Q_INDEX = {name: i for i, name in enumerate(
    ("x_P", "y_P", "yaw", "roll", "steer", "theta_R", "theta_F", "roll_rate", "steer_rate", "theta_F_rate"))}


@dataclass
class RideResult:
    """Time series of one ride (one sample per control step, sample 0 = the initial state) and its metrics.

    t (n,) s; q (n, 10) minimal coordinates; t0 (n,) distance d(P, P_P0) in m; s (n,) arc length of
    P_P0 along the path, unwrapped (m); preview (n, 5) the preview vector t_P (m); action (n,) the
    steering set angle chosen from sample i (rad; NaN at the last sample); P, Q (n, 2) rear and front
    contact points in G (m); observation (n, n_obs) the policy's inputs.
    """

    policy: str
    settings: str
    path_name: str
    speed: float
    t: np.ndarray
    q: np.ndarray
    t0: np.ndarray
    s: np.ndarray
    preview: np.ndarray
    action: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    observation: np.ndarray
    mean_distance: float
    max_distance: float
    failed: bool
    failure_reason: str
    completed: bool              # reached the end condition (lap, path end or duration)
    preview_spacing: float       # m, distance between preview points along the path
    wall_time_s: float
    clipped_actions: int = 0
    path: Any = field(default=None, repr=False)   # the whipple_rl.paths.Path ridden
    ode2: np.ndarray | None = field(default=None, repr=False)  # (n, n_ode2) Exudyn ODE2 coordinates, if recorded

    @property
    def steps(self) -> int:
        """Control steps made."""
        return int(len(self.t) - 1)

    @property
    def roll(self) -> np.ndarray:
        return self.q[:, Q_INDEX["roll"]]

    @property
    def steer(self) -> np.ndarray:
        return self.q[:, Q_INDEX["steer"]]

    def preview_points(self, i: int, n: int = 5) -> np.ndarray:
        """(n, 2) positions of P_P0 .. P_P(n-1) in G at sample ``i`` (needs ``path``)."""
        if self.path is None:
            raise ValueError("this result carries no path")
        s0 = float(self.s[i])
        pts = []
        for k in range(n):
            sk = s0 + k * self.preview_spacing
            if self.path.closed:
                sk = sk % self.path.length
            else:
                sk = min(sk, self.path.length)
            pts.append(np.asarray(self.path.position(sk), dtype=float))
        return np.array(pts)

    def element_index(self) -> np.ndarray:
        """(n,) index of the path element holding P_P0 at each sample (needs ``path``)."""
        if self.path is None:
            raise ValueError("this result carries no path")
        return self.path._split(self.s)[1].astype(np.int64)   # Path.element_at, vectorised

    def default_segments(self) -> tuple[dict, str | None]:
        """(name -> element indices, name of the rest row or None): the default segmentation of
        ``segment_metrics``: ``BENCHMARK_SEGMENTS`` and ``"other"`` (the straights) on the benchmark
        path, else one segment per element kind (``"line"``, ``"arc"``, ``"lane_change"``), no rest."""
        from whipple_rl.paths import BENCHMARK_ELEMENTS, BENCHMARK_SEGMENTS

        if self.path is None:
            raise ValueError("this result carries no path")
        if tuple(self.path.elements) == tuple(BENCHMARK_ELEMENTS):
            return dict(BENCHMARK_SEGMENTS), "other"
        kinds: dict = {}
        for k, e in enumerate(self.path.elements):
            name = "".join("_" + c.lower() if c.isupper() else c for c in type(e).__name__).lstrip("_")
            kinds.setdefault(name, []).append(k)
        return kinds, None

    def segment_metrics(self, segments=None, rest: str | None = "other") -> list:
        """Mean and max distance per segment of the path (``metrics.segment_metrics`` rows).

        ``segments``: name -> element indices (``rest`` names the row of the other samples); default:
        :meth:`default_segments`.
        """
        from whipple_rl.evaluation.metrics import segment_metrics

        if segments is None:
            segments, rest = self.default_segments()
        return segment_metrics(self.t0, self.element_index(), segments, rest=rest)

    def summary(self) -> dict:
        """The result row of ``whipple-rl evaluate`` (without the path kind and policy label)."""
        return {"speed": self.speed, "mean_distance": self.mean_distance, "max_distance": self.max_distance,
                "failed": self.failed, "failure_reason": self.failure_reason, "steps": self.steps,
                "ride_time_s": float(self.t[-1]), "completed": self.completed, "wall_time_s": self.wall_time_s}


def _preview_spacing(settings_name: str, speed: float) -> float:
    from whipple_rl.settings import PREVIEW_TIME, get_settings

    spacing = get_settings(settings_name).preview_spacing
    return float(speed) * PREVIEW_TIME if spacing == "velocity" else float(spacing)


# one env per (process, settings): building the Exudyn system once is the expensive part
_ENV_CACHE: dict[str, Any] = {}


def _get_env(settings_name: str):
    env = _ENV_CACHE.get(settings_name)
    if env is None:
        from whipple_rl.envs import make_env

        env = make_env(settings_name, seed=0, initial_state="reference", max_episode_steps=math.inf)
        _ENV_CACHE[settings_name] = env
    return env


def _failure_from_step(nxt, eta_y: float, eta_roll: float) -> str:
    if bool(nxt["solver_failed"].item()):
        return "solver"
    roll = float(nxt["q"][Q_INDEX["roll"]].item())
    if not math.isfinite(roll) or abs(roll) > eta_roll:
        return "roll"
    t0 = float(nxt["t0_rear"].item())
    if not math.isfinite(t0) or t0 > eta_y:
        return "distance"
    return "terminated"


def ride(policy, path, speed: float, duration: float | None = None, settings: str | None = None,
         label: str | None = None, path_name: str | None = None, max_time: float | None = None,
         record_ode2: bool = False, until_s: float | None = None,
         on_steps: Callable[[int], None] | None = None, env=None) -> RideResult:
    """Ride ``policy`` along ``path`` at ``speed`` (m/s) from the path's start in the reference configuration.

    policy: a policy object or anything ``load_policy`` accepts ("lqr", a file, a run folder).
    path: a ``whipple_rl.paths.Path`` or ``"benchmark"``.
    duration: ride time in s; ``None`` rides once around a closed path (to the end of an open one).
    settings: the env settings (default: the policy's own; the observation layouts must match).
    max_time: safety limit in s for ``duration=None`` (default: 3 x path length / speed + 30 s).
    record_ode2: also record Exudyn's ODE2 coordinates per control step (for a solution file).
    until_s: end the ride (completed) once P_P0 has travelled this arc length (m) along the path.
    on_steps: called with the number of control steps made since its last call (every 25 steps
    and at the end), e.g. to drive a progress bar.
    env: the env to ride in, e.g. ``make_env(settings, params=..., config=...)`` for another bicycle
    or steering drive (its reset options are set here); default: one cached env per settings with
    the benchmark bicycle.
    The ride ends early when the bicycle fails: |roll| > 45 deg (``"roll"``), d(P, P_P0) > 3.5 m
    (``"distance"``), a solver failure (``"solver"``), or when the policy raises or returns a
    non-finite angle (``"policy: ..."``).
    """
    import torch

    from whipple_rl.envs import ETA_ROLL, ETA_Y
    from whipple_rl.evaluation.policies import load_policy

    speed = check_speed(speed)
    if duration is not None and not (math.isfinite(float(duration)) and float(duration) > 0):
        raise ValueError(f"duration must be > 0 s or None, got {duration!r}")
    label = label if label is not None else (policy if isinstance(policy, str) else getattr(policy, "source", "") or
                                             type(policy).__name__)
    policy = load_policy(policy, settings=settings)
    settings = settings or policy.settings
    if isinstance(path, str):
        if path != "benchmark":
            raise ValueError(f"path must be a whipple_rl.paths.Path or 'benchmark', got {path!r}")
        from whipple_rl.paths import benchmark_path

        path, path_name = benchmark_path(), path_name or "benchmark"
    path_name = path_name or "path"
    length = float(path.length)
    if duration is None and max_time is None:
        max_time = 3.0 * length / speed + 30.0

    env = _get_env(settings) if env is None else env
    env.set_reset_options(path=path, speed=speed, initial_state="reference", max_episode_steps=math.inf)
    start = _time.perf_counter()
    td = env.reset()
    n_obs = int(td["observation"].shape[-1])
    if n_obs != len(policy.feature_names):
        raise ValueError(f"policy expects {len(policy.feature_names)} observation entries "
                         f"({', '.join(policy.feature_names)}) but settings {settings!r} give {n_obs}")

    rows_t, rows_q, rows_t0, rows_s, rows_prev, rows_act, rows_P, rows_Q, rows_obs = ([] for _ in range(9))
    rows_ode2 = []
    system_data = env.base_env.sim.mbs.systemData if record_ode2 else None

    def record(data):
        if system_data is not None:
            rows_ode2.append(np.array(system_data.GetODE2Coordinates(), dtype=float))
        rows_t.append(float(data["time"].item()))
        rows_q.append(data["q"].numpy().astype(float).copy())
        rows_t0.append(float(data["t0_rear"].item()))
        rows_s.append(float(data["path_s"].item()))
        rows_prev.append(data["t_P"].numpy().astype(float).copy())
        rows_P.append(data["rear_contact"].numpy().astype(float).copy())
        rows_Q.append(data["front_contact"].numpy().astype(float).copy())
        rows_obs.append(data["observation"].numpy().astype(np.float32).copy())

    record(td)
    progress = 0.0          # unwrapped arc length travelled by P_P0 (m)
    s_prev = rows_s[0]
    reason, completed, at_open_end = "", False, False
    clip0 = None
    while True:
        obs = rows_obs[-1]
        try:
            action = float(np.asarray(policy(obs), dtype=float).reshape(-1)[0])
        except Exception as exc:  # noqa: BLE001 - a policy error ends (and fails) this ride, not the sweep
            reason = f"policy: {type(exc).__name__}: {exc}"
            break
        if not math.isfinite(action):
            reason = f"policy: non-finite steering set angle ({action})"
            break
        rows_act.append(action)
        td["action"] = torch.tensor([action], dtype=torch.float32)
        td = env.step(td)
        nxt = td["next"]
        record(nxt)
        if clip0 is None:
            clip0 = int(nxt["clip_count"].item()) - int(bool(nxt["action_clipped"].item()))
        s_now = rows_s[-1]
        ds = s_now - s_prev
        if path.closed:  # P_P0 jumped over the start of the closed path
            if ds < -0.5 * length:
                ds += length
            elif ds > 0.5 * length:
                ds -= length
        progress += ds
        s_prev = s_now
        if bool(nxt["terminated"].item()):
            reason = _failure_from_step(nxt, ETA_Y, ETA_ROLL)
            break
        t_now = rows_t[-1] - rows_t[0]
        if until_s is not None and progress >= until_s:
            completed = True
            break
        if not path.closed and s_now >= length - 1e-3:   # the end of an open path ends every ride (path_s is float32)
            completed = at_open_end = True
            break
        if duration is not None:
            if t_now >= float(duration) - 1e-9:
                completed = True
                break
        else:
            if path.closed and progress >= length:
                completed = True
                break
            if t_now >= max_time:
                break
        if on_steps is not None and len(rows_act) % 25 == 0:
            on_steps(25)
        td = nxt   # the next step's input: its observations (step_mdp without the copying)
    if on_steps is not None and len(rows_act) % 25:
        on_steps(len(rows_act) % 25)
    rows_act.append(float("nan"))
    wall = _time.perf_counter() - start
    clip_count = int(nxt["clip_count"].item()) - (clip0 or 0) if clip0 is not None else 0
    if at_open_end:
        # the last step may carry P past the end of an open path (P_P0 sticks to the end point):
        # drop samples beyond the end so that the overshoot is not counted as a distance
        end_xy = np.asarray(path.position(length), dtype=float)
        tangent = np.array([math.cos(float(path.heading(length))), math.sin(float(path.heading(length)))])
        while len(rows_t) > 2 and float((rows_P[-1] - end_xy) @ tangent) > 1e-9:
            for rows in (rows_t, rows_q, rows_t0, rows_s, rows_prev, rows_P, rows_Q, rows_obs):
                rows.pop()
            if rows_ode2:
                rows_ode2.pop()
            rows_act.pop()
            rows_act[-1] = float("nan")

    t0 = np.array(rows_t0)
    s = np.array(rows_s)
    # unwrap s for a closed path so that it grows monotonically over the lap
    if path.closed and len(s) > 1:
        jumps = np.diff(s)
        corr = np.where(jumps < -0.5 * length, length, np.where(jumps > 0.5 * length, -length, 0.0))
        s = s.copy()
        s[1:] += np.cumsum(corr)
    finite_t0 = np.where(np.isfinite(t0), t0, np.nan)
    mean_d, max_d = distance_metrics(finite_t0[np.isfinite(finite_t0)])
    return RideResult(
        policy=str(label), settings=settings, path_name=path_name, speed=speed,
        t=np.array(rows_t) - rows_t[0], q=np.array(rows_q), t0=t0, s=s, preview=np.array(rows_prev),
        action=np.array(rows_act), P=np.array(rows_P), Q=np.array(rows_Q), observation=np.array(rows_obs),
        mean_distance=mean_d, max_distance=max_d, failed=bool(reason), failure_reason=reason,
        completed=completed, preview_spacing=_preview_spacing(settings, speed), wall_time_s=wall,
        clipped_actions=max(clip_count, 0), path=path, ode2=np.array(rows_ode2) if record_ode2 else None,
    )
