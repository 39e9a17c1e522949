"""``WhippleBicycleEnv``: the Exudyn Whipple bicycle riding along a path, as a TorchRL ``EnvBase``.

One env = one bicycle simulation (built once) + one path (a python object, ``env.path``). The base env
computes the path-relative quantities every transform needs (arc length and distance of the nearest
path points to both contact points); the settings-dependent parts (q', preview, reward, observation
vector) are TorchRL transforms (``whipple_rl.transforms``), composed by ``make_env``.

Termination (|roll| > eta_roll, d(P, P_P0) > eta_y, solver failure) and the paper's episode windows
live in the base env, because they decide when the env resets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from .ranges import ResetRanges

ETA_Y = 3.5                 #: distance threshold eta_y, m
ETA_ROLL = math.pi / 4.0    #: roll threshold eta_roll (45 deg), rad
N_MAX = 1200                #: steps of a full paper episode window (60 s)
N_MIN = 800                 #: a failure ends the paper episode window only after this many steps
STEER_LIMIT = math.radians(70.0)
PATH_CHUNK_STEPS = 400      #: a random path (and each extension) covers this many steps of riding
PATH_CHUNK_MIN = 60.0       #: m, shortest random path / extension
PATH_EXTEND_MARGIN = 30.0   #: m, extend when the rider is this close to the end (+ the preview)

FLOAT_KEYS = (("q", 10), ("rear_contact", 2), ("front_contact", 2), ("speed", 1), ("path_s", 1),
              ("path_s_front", 1), ("t0_rear", 1), ("t0_front", 1), ("time", 1))
INT_KEYS = ("ride_step", "window_step", "full_windows", "clip_count")
BOOL_KEYS = ("window_end", "window_full", "solver_failed", "action_clipped")

_UNSET = object()
_FLOAT_KEYS = tuple(k for k, _ in FLOAT_KEYS)
_FLOAT_SIZES = tuple(n for _, n in FLOAT_KEYS)
_DONE_KEYS = ("terminated", "truncated", "done")
#: every observation key the base env can emit
BASE_KEYS = _FLOAT_KEYS + INT_KEYS + BOOL_KEYS


@dataclass
class RideState:
    """What the env tracks along one ride, as plain data (a step's updates are plain attribute writes,
    not ``nn.Module.__setattr__`` calls on the env, about 4 us each). s, s_front: arc length (m) of
    the path point nearest to the rear (P) and front (Q) contact; ride_step: control steps since the
    reset; window_step: steps in the current episode window; full_windows: windows of this ride that
    ran their full n_max steps; last_float: the last output's float entries (for a solver failure)."""

    s: float = 0.0
    s_front: float = 0.0
    ride_step: int = 0
    window_step: int = 0
    full_windows: int = 0
    last_float: np.ndarray = field(default_factory=lambda: np.zeros(sum(_FLOAT_SIZES), dtype=np.float32))


def _check_initial_state(initial_state):
    if isinstance(initial_state, str):
        if initial_state not in ("random", "reference"):
            raise ValueError(f"initial_state must be 'random', 'reference' or an array (10,), "
                             f"got {initial_state!r}")
        return initial_state
    q = np.asarray(initial_state, dtype=float)
    if q.shape != (10,) or not np.all(np.isfinite(q)):
        raise ValueError(f"initial_state as an array must be finite with shape (10,), got shape {q.shape}")
    return q.copy()


def _check_max_steps(max_episode_steps):
    if max_episode_steps is None or max_episode_steps == math.inf:
        return max_episode_steps
    if isinstance(max_episode_steps, bool) or int(max_episode_steps) != max_episode_steps or max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be None, a positive int or math.inf, got {max_episode_steps!r}")
    return int(max_episode_steps)


#: how a reset draws the speed from ``ranges.speed`` = (a, b): "uniform" (the paper's), or "arcsine":
#: a + (b - a) * Beta(1/2, 1/2), whose density rises towards both ends (a fifth of the draws in the lowest
#: tenth of the interval, against a tenth uniformly; the middle fifth gets an eighth)
SPEED_SAMPLING = ("uniform", "arcsine")


def draw_speed(rng: np.random.Generator, interval, sampling: str = "uniform") -> float:
    """One speed (m/s) drawn from ``interval`` = (a, b) the ``SPEED_SAMPLING`` way ``sampling`` names."""
    a, b = (float(v) for v in interval)
    if sampling == "arcsine":
        return a + (b - a) * float(rng.beta(0.5, 0.5))
    return float(rng.uniform(a, b))


def _check_speed(speed):
    if speed is None:
        return None
    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive finite number in m/s, got {speed!r}")
    return speed


class WhippleBicycleEnv(EnvBase):
    """The Whipple benchmark bicycle (Exudyn) on a path, steered by its steering set angle.

    Args:
        params: ``BicycleParameters`` (default: the benchmark bicycle).
        config: ``SimulationConfig`` (default: 0.005 s steps, 10 per control step of 0.05 s).
        ranges: ``ResetRanges`` the reset draws from (default: curriculum part 1).
        path: a ``whipple_rl.paths.Path`` to ride on every reset (the bicycle starts at its start), or
            None for a fresh random path per reset.
        speed: fixed forward velocity (m/s), or None to draw it from ``ranges.speed``.
        speed_sampling: how that draw is made, ``SPEED_SAMPLING``: "uniform" (default, the paper's) or
            "arcsine" (more rides near both ends of the interval).
        initial_state: "random" (Table 4), "reference" (upright, straight ahead, wheel angles and rates
            zero) or a q array (10,).
        max_episode_steps: None (the paper's rule: truncate after the ride covered two whole n_max
            windows), a positive int (truncate after that many steps), or math.inf (never truncate).
        eta_y, eta_roll: termination thresholds (m, rad) on d(P, P_P0) and |roll|.
        n_max, n_min: the paper's episode-window lengths (steps).
        seed: seed of the env's numpy generator (also settable with ``set_seed``).
        keys: the observation keys to emit (default: all of BASE_KEYS); fewer keys make every step
            cheaper (TorchRL's per-step work grows with the number of entries). The front contact
            point's projection is skipped when neither ``path_s_front`` nor ``t0_front`` is emitted.
        wrap_wheel_angles: report theta_R and theta_F in ``q`` modulo 2 pi, in [-pi, pi) (default),
            the interval the reset draws them from (paper Table 4). The wheels are rotationally
            symmetric, so nothing physical depends on it; unwrapped they grow by v / r rad per second
            (over 300 rad in a 30 s ride), a drifting network input that slows learning.

    Observation keys (float32 unless noted, see docs/environment.md): q (10,), rear_contact (2,),
    front_contact (2,), speed, path_s, path_s_front, t0_rear, t0_front, time (1,); int64 (1,):
    ride_step, window_step, full_windows, clip_count; bool (1,): window_end, window_full,
    solver_failed, action_clipped. Action: "action" (1,) steering set angle in rad, [-70, 70] deg.
    The base reward is the linear path reward of the rear contact point (the ``prop`` reward);
    ``PathFollowingReward`` replaces it per settings. ``env.ride`` (a ``RideState``) holds the current
    ride's arc lengths and counters, ``env.counters`` a copy of the counters.
    """

    batch_locked = True

    def __init__(self, params=None, config=None, ranges: Optional[ResetRanges] = None, path=None,
                 speed: Optional[float] = None, speed_sampling: str = "uniform", initial_state="random",
                 max_episode_steps=None,
                 eta_y: float = ETA_Y, eta_roll: float = ETA_ROLL, n_max: int = N_MAX, n_min: int = N_MIN,
                 seed: Optional[int] = None, keys: Optional[Sequence[str]] = None,
                 wrap_wheel_angles: bool = True, device=None):
        from ..bicycle import BicycleParameters, BicycleSimulation, SimulationConfig, STEER_SET_LIMIT

        super().__init__(device=device, batch_size=torch.Size([]))
        if not (eta_y > 0 and eta_roll > 0):
            raise ValueError(f"eta_y and eta_roll must be > 0, got {eta_y!r}, {eta_roll!r}")
        if not (isinstance(n_max, int) and isinstance(n_min, int) and 1 <= n_min <= n_max):
            raise ValueError(f"n_min and n_max must be ints with 1 <= n_min <= n_max, got {n_min!r}, {n_max!r}")
        if ranges is not None and not isinstance(ranges, ResetRanges):
            raise ValueError(f"ranges must be a ResetRanges, got {type(ranges).__name__}")
        self.params = params if params is not None else BicycleParameters()
        self.config = config if config is not None else SimulationConfig()
        self.sim = BicycleSimulation(self.params, self.config)
        self.steer_limit = float(STEER_SET_LIMIT)
        self.eta_y = float(eta_y)
        self.eta_roll = float(eta_roll)
        self.n_max = n_max
        self.n_min = n_min
        self.wrap_wheel_angles = bool(wrap_wheel_angles)
        self.ranges = ranges if ranges is not None else ResetRanges.for_part(1)
        self._path_option = path
        self._speed_option = _check_speed(speed)
        if speed_sampling not in SPEED_SAMPLING:
            raise ValueError(f"speed_sampling must be one of {SPEED_SAMPLING}, got {speed_sampling!r}")
        self.speed_sampling = speed_sampling
        self._initial_state = _check_initial_state(initial_state)
        self._max_episode_steps = _check_max_steps(max_episode_steps)
        self._rng = np.random.default_rng(seed)
        self._set_emitted(keys)
        self.path = path
        self._random_path = path is None
        self._path_ranges = self.ranges.path
        self._make_specs()
        self.ride = RideState()
        self._reset_count = 0
        self._clip_offset = 0
        self._nominal = (self.params, self.config.drive)
        self._next_bicycle = None       # (params, drive, pushes) for the next reset (set_bicycle)
        self._pushes = None             # lateral pushes of the current ride (set_bicycle)

    # ------------------------------------------------------------------ specs
    def _set_emitted(self, keys) -> None:
        if keys is None:
            keys = BASE_KEYS
        unknown = [k for k in keys if k not in BASE_KEYS]
        if unknown:
            raise ValueError(f"keys {unknown} are not keys of WhippleBicycleEnv; valid: {', '.join(BASE_KEYS)}")
        self.emitted_keys = tuple(k for k in BASE_KEYS if k in keys)
        self._output_keys = self.emitted_keys + _DONE_KEYS
        self._front = "path_s_front" in keys or "t0_front" in keys

    def _make_specs(self) -> None:
        keys = set(self.emitted_keys)
        obs = {key: Unbounded(shape=(n,), dtype=torch.float32) for key, n in FLOAT_KEYS if key in keys}
        obs.update({key: Unbounded(shape=(1,), dtype=torch.int64) for key in INT_KEYS if key in keys})
        obs.update({key: Categorical(2, shape=(1,), dtype=torch.bool) for key in BOOL_KEYS if key in keys})
        self.observation_spec = Composite(obs, shape=())
        self.action_spec = Bounded(low=-self.steer_limit, high=self.steer_limit, shape=(1,),
                                   dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)
        self.full_done_spec = Composite(
            done=Categorical(2, shape=(1,), dtype=torch.bool),
            terminated=Categorical(2, shape=(1,), dtype=torch.bool),
            truncated=Categorical(2, shape=(1,), dtype=torch.bool),
            shape=())

    # ------------------------------------------------------------------ control
    def set_reset_ranges(self, ranges: ResetRanges) -> None:
        """Use ``ranges`` from the next reset on (curriculum control). Through a ParallelEnv,
        ``penv.set_reset_ranges(r)`` calls this on every worker."""
        if not isinstance(ranges, ResetRanges):
            raise ValueError(f"ranges must be a ResetRanges, got {type(ranges).__name__}")
        self.ranges = ranges

    def get_reset_ranges(self) -> ResetRanges:
        """The ranges the next reset draws from."""
        return self.ranges

    def set_reset_options(self, path=_UNSET, speed=_UNSET, initial_state=_UNSET,
                          max_episode_steps=_UNSET) -> None:
        """Change the reset options (see the class docstring) for all following resets; an argument
        left out keeps its value. ``path=None`` goes back to random paths, ``speed=None`` to the ranges."""
        if speed is not _UNSET:
            self._speed_option = _check_speed(speed)
        if initial_state is not _UNSET:
            self._initial_state = _check_initial_state(initial_state)
        if max_episode_steps is not _UNSET:
            self._max_episode_steps = _check_max_steps(max_episode_steps)
        if path is not _UNSET:
            if path is not None and not hasattr(path, "project"):
                raise ValueError(f"path must be a whipple_rl.paths.Path or None, got {type(path).__name__}")
            self._path_option = path

    def get_reset_options(self) -> dict:
        """The current reset options."""
        return dict(path=self._path_option, speed=self._speed_option, initial_state=self._initial_state,
                    max_episode_steps=self._max_episode_steps)

    def set_bicycle(self, params=None, drive=None, pushes=None) -> None:
        """Ride another bicycle, steering drive and pushes from the next reset on (domain
        randomisation, robustness rides).

        params: ``BicycleParameters``; drive: ``SteeringDrive``; None: those the env was made with
        (``set_bicycle()`` goes back to nominal). pushes: an object with ``force_at(t)`` -> lateral
        force in N (positive to the left) on the rear frame at time t s of the ride, e.g. a
        ``whipple_rl.scenarios.LateralPushes``; None: no pushes. A changed bicycle or drive rebuilds
        the Exudyn system at that reset (about 5 ms on one core).
        """
        from ..bicycle import BicycleParameters, SteeringDrive

        params = self._nominal[0] if params is None else params
        drive = self._nominal[1] if drive is None else drive
        if not isinstance(params, BicycleParameters) or not isinstance(drive, SteeringDrive):
            raise ValueError(f"set_bicycle takes a BicycleParameters and a SteeringDrive, got "
                             f"{type(params).__name__} and {type(drive).__name__}")
        if pushes is not None and not callable(getattr(pushes, "force_at", None)):
            raise ValueError(f"pushes must have force_at(t) (e.g. a LateralPushes) or be None, got {pushes!r}")
        self._next_bicycle = (params, drive, pushes)

    def reset_windows(self) -> None:
        """Restart the paper's episode-window clock (window_step = 0) at the next step."""
        self.ride.window_step = 0
        self.ride.full_windows = 0

    @property
    def counters(self) -> dict:
        """Current ride and window counters (python ints)."""
        return dict(ride_step=self.ride.ride_step, window_step=self.ride.window_step,
                    full_windows=self.ride.full_windows, clip_count=int(self.sim.clip_count) - self._clip_offset,
                    resets=self._reset_count)

    # ------------------------------------------------------------------ EnvBase API
    def _set_seed(self, seed: Optional[int]) -> None:
        """Seed the reset generator; also restarts the window clock and the clip count, so that a
        seeded env replays exactly."""
        self._rng = np.random.default_rng(seed)
        self.reset_windows()
        self._clip_offset = int(self.sim.clip_count)

    def _initial_q(self) -> tuple[np.ndarray, object]:
        """Draw q0 (10,) and the path for a new ride."""
        from ..bicycle import minimal_state
        from ..paths import random_path

        rng, r = self._rng, self.ranges
        speed = self._speed_option if self._speed_option is not None else draw_speed(rng, r.speed, self.speed_sampling)
        path = self._path_option
        init = self._initial_state
        if isinstance(init, np.ndarray):
            q0 = init.copy()
        else:
            if path is not None:
                x, y = (float(v) for v in path.position(0.0))
                heading = float(path.heading(0.0))
                # the path's start tangent lies within yaw +- 5 deg <=> yaw within heading +- 5 deg
                yaw = heading if init == "reference" else heading + float(rng.uniform(-1, 1)) * r.path_heading_offset
            elif init == "reference":
                x = y = yaw = 0.0
            else:
                x, y = (float(v) for v in rng.uniform(*r.position, size=2))
                yaw = float(rng.uniform(*r.yaw))
            if init == "reference":
                q0 = minimal_state(speed=speed, x_P=x, y_P=y, yaw=yaw)
            else:
                q0 = minimal_state(speed=speed, x_P=x, y_P=y, yaw=yaw,
                                   roll=float(rng.uniform(*r.roll)), steer=float(rng.uniform(*r.steer)),
                                   theta_R=float(rng.uniform(*r.wheel_angle)),
                                   theta_F=float(rng.uniform(*r.wheel_angle)),
                                   roll_rate=float(rng.uniform(*r.roll_rate)),
                                   steer_rate=float(rng.uniform(*r.steer_rate)))
        if path is None:
            path = random_path(rng, ranges=r.path, start=(float(q0[0]), float(q0[1])), heading=float(q0[2]),
                               min_length=self._chunk_length(float(q0[9]) * self.params.r_F),
                               heading_tolerance=r.path_heading_offset)
        return np.asarray(q0, dtype=float), path

    def _chunk_length(self, speed: float) -> float:
        """Length (m) of a random path at reset and of each extension: PATH_CHUNK_STEPS of riding."""
        return max(PATH_CHUNK_MIN, abs(speed) * self.config.control_period * PATH_CHUNK_STEPS)

    def _maybe_extend_path(self, speed: float) -> None:
        """Extend a random path before the rider nears its end (same element statistics).

        Random paths are drawn short at reset and grown during the ride, so resets stay cheap and
        rides of any length see a path of the paper's family. The continuation is a fresh
        ``random_path`` whose first element (drawn with the no-arc-first rule) is dropped, so the
        appended elements follow the paper's 40/40/20 mix exactly.
        """
        path = self.path
        if path.length - self.ride.s > PATH_EXTEND_MARGIN + 4.0 * abs(speed) * 0.4:
            return
        from ..paths import Path, random_path

        chunk = random_path(self._rng, ranges=self._path_ranges, start=(0.0, 0.0), heading=0.0,
                            min_length=self._chunk_length(speed), heading_tolerance=0.0)
        self.path = Path.from_elements(path.elements + tuple(chunk.elements[1:]), start=path.start,
                                       heading=path.start_heading, closed=False)

    def _reset(self, tensordict: Optional[TensorDictBase] = None, **kwargs) -> TensorDictBase:
        if self._next_bicycle is not None:
            self._rebuild(*self._next_bicycle)
        q0, path = self._initial_q()
        self.sim.reset(q0)
        self.path = path
        self._random_path = self._path_option is None
        self._path_ranges = self.ranges.path
        self._reset_count += 1
        self.ride.ride_step = 0
        self.ride.full_windows = 0
        P = np.asarray(self.sim.rear_contact, dtype=float)
        Q = np.asarray(self.sim.front_contact, dtype=float)
        self.ride.s = float(path.project(P))
        self.ride.s_front = float(path.project(Q)) if self._front else 0.0
        return self._output(np.asarray(self.sim.q, dtype=float), P, Q, float(self.sim.speed),
                            float(self.sim.time), *self._distances(P, Q), reward=None, terminated=False, truncated=False,
                            window_end=False, window_full=False, solver_failed=False, clipped=False)

    def _rebuild(self, params, drive, pushes) -> None:
        """The pushes, and a new simulation of ``params`` and ``drive`` unless both are the current ones."""
        import dataclasses

        from ..bicycle import BicycleSimulation

        self._next_bicycle, self._pushes = None, pushes
        if params == self.params and drive == self.config.drive:
            return
        clips = int(self.sim.clip_count)
        self.params, self.config = params, dataclasses.replace(self.config, drive=drive)
        self.sim = BicycleSimulation(self.params, self.config)
        self.sim.clip_count = clips

    def _distances(self, P, Q) -> tuple[float, float]:
        """d(P, P_P0) and d(Q, P_Q0) in m for the current arc lengths (the second is 0 when the front
        projection is not computed)."""
        path = self.path
        x, y = path.position(self.ride.s)
        t0_rear = math.hypot(P[0] - x, P[1] - y)
        if not self._front:
            return t0_rear, 0.0
        x, y = path.position(self.ride.s_front)
        return t0_rear, math.hypot(Q[0] - x, Q[1] - y)

    def _output(self, q, P, Q, speed, time, t0_rear, t0_front, reward, terminated, truncated, window_end,
                window_full, solver_failed, clipped) -> TensorDictBase:
        """The step (or reset) output: a TensorDict of the emitted keys, the done keys and the reward
        (None on reset). The float entries are views of one float32 array (kept for a solver failure)."""
        ride = self.ride
        scalars = [speed, ride.s, ride.s_front, t0_rear, t0_front, time]
        floats = np.concatenate([q, P, Q, scalars]).astype(np.float32)
        if self.wrap_wheel_angles:  # theta_R, theta_F in [-pi, pi)
            floats[5:7] = (q[5:7] + math.pi) % (2.0 * math.pi) - math.pi
        ride.last_float = floats
        ints = [ride.ride_step, ride.window_step, ride.full_windows, int(self.sim.clip_count) - self._clip_offset]
        bools = [window_end, window_full, solver_failed, clipped, terminated, truncated, terminated or truncated]
        # torch.from_numpy(np.array(...)) costs a third of torch.tensor(...) for these short lists
        entries = dict(zip(_FLOAT_KEYS, torch.from_numpy(floats).split(_FLOAT_SIZES)))
        entries.update(zip(INT_KEYS, torch.from_numpy(np.array(ints, dtype=np.int64)).view(-1, 1).unbind(0)))
        entries.update(zip(BOOL_KEYS + _DONE_KEYS, torch.from_numpy(np.array(bools)).view(-1, 1).unbind(0)))
        out = TensorDict({key: entries[key] for key in self._output_keys}, batch_size=())
        if reward is not None:  # None on reset (no reward there)
            if math.isnan(reward):
                reward = min(1.0, max(0.0, (self.eta_y - t0_rear) / self.eta_y))
            out.set("reward", torch.from_numpy(np.array([reward], dtype=np.float32)))
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action", None)
        if action is None:
            raise KeyError("the step's input has no 'action' (steering set angle in rad, shape (1,))")
        if action.shape != (1,):
            raise ValueError(f"action must have shape (1,) (steering set angle in rad), got shape "
                             f"{tuple(action.shape)}")
        steer_set = action.item()
        if not math.isfinite(steer_set):
            raise ValueError(f"action must be finite, got {steer_set!r}")
        if self._pushes is not None:
            self.sim.set_lateral_force(self._pushes.force_at(self.sim.time))
        res = self.sim.step(steer_set)
        q = np.asarray(res.q, dtype=float)
        P = np.asarray(res.rear_contact, dtype=float)
        Q = np.asarray(res.front_contact, dtype=float)
        # BicycleSimulation.step reports ok only for a finite state (q, P = q[:2], Q)
        solver_failed = not res.ok
        ride = self.ride
        ride.ride_step = ride_step = ride.ride_step + 1
        ride.window_step = window_step = ride.window_step + 1
        if solver_failed:
            # keep the last valid state in the output so no NaN reaches a replay buffer
            f = ride.last_float
            q, P, Q = f[0:10].astype(float), f[10:12].astype(float), f[12:14].astype(float)
            speed, time = float(f[14]), float(res.time) if math.isfinite(res.time) else float(f[19])
            t0_rear, t0_front = self._distances(P, Q)
        else:
            speed = float(q[9]) * self.params.r_F
            if self._random_path:
                self._maybe_extend_path(speed)
            path = self.path
            ride.s, t0_rear = path.nearest(P, s_hint=ride.s)
            t0_front = 0.0
            if self._front:
                ride.s_front, t0_front = path.nearest(Q, s_hint=ride.s_front)
            time = float(res.time)
        # failure thresholds (paper section 4.1): |roll| > eta_roll or d(P, P_P0) > eta_y
        failed = solver_failed or abs(q[3]) > self.eta_roll or t0_rear > self.eta_y
        window_full = window_step >= self.n_max
        window_end = window_full or (failed and window_step >= self.n_min)
        if window_full and not failed and ride_step >= window_step:
            ride.full_windows += 1  # this ride covered the whole window
        if self._max_episode_steps is None:
            truncated = (not failed) and ride.full_windows >= 2
        else:
            truncated = (not failed) and ride_step >= self._max_episode_steps
        out = self._output(q, P, Q, speed, time, t0_rear, t0_front, reward=math.nan,
                           terminated=failed, truncated=truncated, window_end=window_end,
                           window_full=window_full, solver_failed=solver_failed, clipped=bool(res.clipped))
        if window_end:
            ride.window_step = 0
        return out
