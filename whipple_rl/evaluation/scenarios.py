"""Scenarios of the robustness suite: what is changed from the nominal ride, as plain data.

A :class:`Scenario` is a tuple of *changes*, each a frozen dataclass:

- :class:`ObservationNoise`: Gaussian noise on the observation the policy sees (per feature, SI);
- :class:`ActionDelay`: the steering set angle applied one or more control steps late;
- :class:`DriveChange`: the steering drive's P and D gains scaled, optionally a torque limit;
- :class:`BicycleChange`: other bicycle parameters (a measured bicycle, factors, values);
- :class:`LateralPushes`: lateral force impulses on the rear frame at given moments;
- :class:`StartChange`: the path begins in a curve, and/or other speeds.

Scenarios compose with ``+`` (``noise + heavier_rider``): the changes are applied in order. Every
change checks its values when it is made (``ValueError``), and a scenario builds its bicycle
parameters and drive once when it is made, so a scenario that makes the bicycle invalid fails
before any simulation.

The measured bicycles (``MEASURED_BICYCLES``) are the benchmark-parameter sets with the rigid rider
"Jason" from Moore (2012), *Human control of a bicycle*, PhD dissertation, University of California,
Davis, as distributed in the ``parameters/`` folder of Moore's HumanControl repository (generated
with the BicycleParameters package).
"""
from __future__ import annotations

import dataclasses
import math
import re
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from whipple_rl.bicycle.parameters import BicycleParameters, SimulationConfig, SteeringDrive

__all__ = ["ActionDelay", "BicycleChange", "DriveChange", "LateralPushes", "MEASURED_BICYCLES",
           "ObservationNoise", "Push", "Scenario", "StartChange", "SENSOR_STD", "sensor_std",
           "heavier_rider"]

#: standard deviation (SI) of each observation feature at noise scale 1: m for positions and the
#: preview t_P, rad for angles, rad/s for rates, 1 for the yaw unit vector's components
SENSOR_STD: dict[str, float] = {
    "x_P": 0.05, "y_P": 0.05,           # m (a good GNSS fix)
    "yaw": 0.01, "yaw_x": 0.01, "yaw_y": 0.01,   # rad / unit vector (0.57 deg)
    "roll": 0.005, "steer": 0.005,      # rad (0.29 deg)
    "theta_R": 0.01, "theta_F": 0.01,   # rad (wheel angles)
    "roll_rate": 0.02, "steer_rate": 0.02,   # rad/s
    "theta_F_rate": 0.2,                # rad/s (0.07 m/s of speed with r_F = 0.35 m)
}
_PATTERN_STD = ((re.compile(r"^t_P\d+$"), 0.05),               # m, lateral preview offsets
                (re.compile(r"(offset|lateral|distance)"), 0.05),  # m
                (re.compile(r"(heading|angle)"), 0.01),           # rad
                (re.compile(r"rate$"), 0.02),                     # rad/s
                (re.compile(r"^speed$"), 0.05))                   # m/s


def sensor_std(name: str) -> float:
    """Standard deviation (SI) of the feature ``name`` at noise scale 1 (0 for an unknown feature)."""
    if name in SENSOR_STD:
        return SENSOR_STD[name]
    for pattern, value in _PATTERN_STD:
        if pattern.search(name):
            return value
    return 0.0


def _pairs(owner: str, name: str, value, allowed: Sequence[str] | None = None) -> tuple:
    """A mapping or (key, number) pairs as a sorted tuple of (str, float) pairs (hashable)."""
    items = value.items() if isinstance(value, Mapping) else value
    out = {}
    for item in items:
        try:
            key, number = item
        except (TypeError, ValueError):
            raise ValueError(f"{owner}.{name} must be a mapping name -> number, got {value!r}") from None
        if allowed is not None and key not in allowed:
            raise ValueError(f"{owner}.{name}: unknown name {key!r}; valid: {', '.join(allowed)}")
        if isinstance(number, bool) or not isinstance(number, (int, float)) or not math.isfinite(number):
            raise ValueError(f"{owner}.{name}[{key!r}] must be a finite number, got {number!r}")
        out[str(key)] = float(number)
    return tuple(sorted(out.items()))


# ---------------------------------------------------------------------------- policy wrappers
class _PolicyWrapper:
    """A policy (callable, ``settings``, ``feature_names``) that wraps another one."""

    def __init__(self, policy):
        self.policy = policy
        self.settings = policy.settings
        self.feature_names = list(policy.feature_names)
        self.source = getattr(policy, "source", "") or type(policy).__name__


class NoisyObservationPolicy(_PolicyWrapper):
    """``policy(obs + noise)``, noise ~ N(0, std) per feature (std in the features' SI units)."""

    def __init__(self, policy, std: np.ndarray, rng: np.random.Generator):
        super().__init__(policy)
        self.std = np.asarray(std, dtype=np.float64)
        if self.std.shape != (len(self.feature_names),):
            raise ValueError(f"std must have one entry per feature ({len(self.feature_names)}), got {self.std.shape}")
        self.rng = rng

    def __call__(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        noise = self.rng.normal(0.0, 1.0, size=obs.shape) * self.std
        return self.policy((obs + noise).astype(np.float32))


class DelayedActionPolicy(_PolicyWrapper):
    """Returns the action the policy chose ``steps`` calls (control steps) earlier; 0 rad before that.

    Stateful: make a fresh one per ride (it rides one observation (n_obs,) at a time)."""

    def __init__(self, policy, steps: int):
        super().__init__(policy)
        self.queue = deque([0.0] * int(steps))

    def __call__(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 1:
            raise ValueError(f"a delayed policy rides one observation at a time, got shape {obs.shape}")
        self.queue.append(float(np.asarray(self.policy(obs), dtype=float).reshape(-1)[0]))
        return np.array([self.queue.popleft()])


class PushingPolicy(_PolicyWrapper):
    """Passes the policy through and, before each control step, sets the lateral force of the pushes
    active at that step's start time on ``sim`` (a ``BicycleSimulation``).

    Stateful (counts its calls: one per control step of ``control_period`` s): one per ride."""

    def __init__(self, policy, sim, pushes: "LateralPushes", control_period: float):
        super().__init__(policy)
        self.sim = sim
        self.pushes = pushes
        self.control_period = float(control_period)
        self.calls = 0

    def __call__(self, obs):
        t = self.calls * self.control_period
        self.calls += 1
        self.sim.set_lateral_force(self.pushes.force_at(t))
        return self.policy(obs)


# ---------------------------------------------------------------------------- changes
@dataclass(frozen=True)
class ObservationNoise:
    """Gaussian noise on the measured observation (the policy sees it; the ride's metrics do not).

    std: feature name -> standard deviation in the feature's SI unit (m, rad, rad/s); None: the
    table ``SENSOR_STD`` (and ``sensor_std`` for other names). scale: multiplies every std.
    Features without an entry get no noise; an explicit name the policy does not observe is a
    ``ValueError`` when the policy is wrapped.
    """

    scale: float = 1.0
    std: tuple | None = None

    def __post_init__(self) -> None:
        if isinstance(self.scale, bool) or not isinstance(self.scale, (int, float)) or not (
                math.isfinite(self.scale) and self.scale >= 0.0):
            raise ValueError(f"ObservationNoise.scale must be a finite number >= 0, got {self.scale!r}")
        if self.std is not None:
            std = _pairs("ObservationNoise", "std", self.std)
            for key, value in std:
                if value < 0.0:
                    raise ValueError(f"ObservationNoise.std[{key!r}] must be >= 0, got {value!r}")
            object.__setattr__(self, "std", std)

    def stds(self, feature_names: Sequence[str]) -> np.ndarray:
        """(n_obs,) standard deviations for these features (scale included)."""
        names = list(feature_names)
        if self.std is None:
            return self.scale * np.array([sensor_std(n) for n in names])
        table = dict(self.std)
        unknown = sorted(set(table) - set(names))
        if unknown:
            raise ValueError(f"ObservationNoise: the policy observes no feature {unknown[0]!r}; "
                             f"its features: {', '.join(names)}")
        return self.scale * np.array([table.get(n, 0.0) for n in names])

    def wrap(self, policy, rng: np.random.Generator):
        return NoisyObservationPolicy(policy, self.stds(policy.feature_names), rng)


@dataclass(frozen=True)
class ActionDelay:
    """The steering set angle is applied ``steps`` control steps (0.05 s each) late."""

    steps: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or not 0 <= self.steps <= 100:
            raise ValueError(f"ActionDelay.steps must be an int in [0, 100] (control steps), got {self.steps!r}")

    def wrap(self, policy, rng=None):
        return DelayedActionPolicy(policy, self.steps) if self.steps else policy


@dataclass(frozen=True)
class DriveChange:
    """The steering drive's gains multiplied by ``p_factor`` and ``d_factor`` (> 0), and its torque
    limited to ``torque_limit`` N m (None: unlimited; two limits: the smaller holds)."""

    p_factor: float = 1.0
    d_factor: float = 1.0
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        for name in ("p_factor", "d_factor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"DriveChange.{name} must be a finite number > 0, got {v!r}")
        if self.torque_limit is not None:
            SteeringDrive(torque_limit=self.torque_limit)   # the drive's own check (ValueError)

    def apply(self, drive: SteeringDrive) -> SteeringDrive:
        limits = [v for v in (drive.torque_limit, self.torque_limit) if v is not None]
        return dataclasses.replace(drive, P=drive.P * self.p_factor, D=drive.D * self.d_factor,
                                   torque_limit=min(limits) if limits else None)


_PARAMETER_NAMES = tuple(f.name for f in dataclasses.fields(BicycleParameters))

#: benchmark parameter sets (bicycle and rigid rider "Jason") of measured bicycles, Moore (2012);
#: lengths m, masses kg, inertias kg m^2, angles rad, benchmark frame (see the module docstring)
MEASURED_BICYCLES: dict[str, dict[str, float]] = {
    "batavus_browser": dict(
        wheelbase=1.121, trail=0.0685808540382, steer_axis_tilt=0.399680398707,
        r_R=0.340958858855, m_R=3.11, I_Rxx=0.0883819364527, I_Ryy=0.152467620286,
        x_B=0.289099434117, z_B=-1.04029228321, m_B=81.86, I_Bxx=11.3557360401, I_Byy=12.2177848012,
        I_Bzz=3.12354397008, I_Bxz=-1.96756380745,
        x_H=0.866949640247, z_H=-0.748236400835, m_H=3.22, I_Hxx=0.253379594731, I_Hyy=0.246138810935,
        I_Hzz=0.0955770796289, I_Hxz=-0.0720452391817,
        r_F=0.34352982332, m_F=2.02, I_Fxx=0.0904106601579, I_Fyy=0.149389340425),
    "batavus_stratos": dict(
        wheelbase=1.037, trail=0.0562699871181, steer_axis_tilt=0.294960643587,
        r_R=0.338477091116, m_R=3.96, I_Rxx=0.0915638688049, I_Ryy=0.154461181315,
        x_B=0.294127677026, z_B=-1.05200527378, m_B=79.22, I_Bxx=10.9466405003, I_Byy=11.3696073243,
        I_Bzz=2.82536413282, I_Bxz=-2.11113087653,
        x_H=0.910657326708, z_H=-0.730281215876, m_H=3.04, I_Hxx=0.176843089463, I_Hyy=0.144573270535,
        I_Hzz=0.0446354617362, I_Hxz=-0.0273368021124,
        r_F=0.340003929196, m_F=3.334, I_Fxx=0.0938708065731, I_Fyy=0.156857407701),
    "bianchi_pista": dict(
        wheelbase=0.989, trail=0.0617300113263, steer_axis_tilt=0.275762021815,
        r_R=0.332088156971, m_R=1.38, I_Rxx=0.0553472759338, I_Ryy=0.0764143975968,
        x_B=0.296304188576, z_B=-1.07198359651, m_B=76.49, I_Bxx=9.97823319202, I_Byy=10.2705785413,
        I_Bzz=2.64767743966, I_Bxz=-2.12302552044,
        x_H=0.906321313298, z_H=-0.732376356772, m_H=2.27, I_Hxx=0.0979880530249, I_Hyy=0.069253053453,
        I_Hzz=0.0396106018108, I_Hxz=-0.0044084941665,
        r_F=0.333838861345, m_F=1.58, I_Fxx=0.0552267034481, I_Fyy=0.10618332427),
    "yellow_reversed_fork": dict(
        wheelbase=0.985, trail=0.180294938773, steer_axis_tilt=0.338593874887,
        r_R=0.341375110244, m_R=2.57, I_Rxx=0.0851494613803, I_Ryy=0.148842851075,
        x_B=0.296242101567, z_B=-1.08750792438, m_B=75.31, I_Bxx=8.98753406165, I_Byy=9.26736806197,
        I_Bzz=2.62419233733, I_Bxz=-2.09822004617,
        x_H=0.918984961179, z_H=-0.816256856812, m_H=2.45, I_Hxx=0.147497046943, I_Hyy=0.119464974274,
        I_Hzz=0.0293802313562, I_Hxz=-0.0171847756143,
        r_F=0.341877060449, m_F=1.9, I_Fxx=0.0876707037111, I_Fyy=0.146703268625),
}


@dataclass(frozen=True)
class BicycleChange:
    """Other bicycle parameters: start from ``base`` ("benchmark" or a key of ``MEASURED_BICYCLES``),
    multiply fields by ``factors`` (name -> factor), then set ``values`` (name -> value, SI,
    benchmark frame). Field names are those of ``BicycleParameters``; an invalid bicycle (negative
    mass, non-positive trail or wheel radius, ...) is a ``ValueError`` here."""

    base: str = "benchmark"
    factors: tuple = ()
    values: tuple = ()

    def __post_init__(self) -> None:
        if self.base != "benchmark" and self.base not in MEASURED_BICYCLES:
            raise ValueError(f"BicycleChange.base must be 'benchmark' or one of {', '.join(MEASURED_BICYCLES)}, "
                             f"got {self.base!r}")
        object.__setattr__(self, "factors", _pairs("BicycleChange", "factors", self.factors, _PARAMETER_NAMES))
        object.__setattr__(self, "values", _pairs("BicycleChange", "values", self.values, _PARAMETER_NAMES))
        self.apply(BicycleParameters())   # the check

    def apply(self, params: BicycleParameters) -> BicycleParameters:
        if self.base != "benchmark":
            params = BicycleParameters(**MEASURED_BICYCLES[self.base])
        changed = {name: getattr(params, name) * f for name, f in self.factors}
        changed.update(dict(self.values))
        return dataclasses.replace(params, **changed) if changed else params


def heavier_rider(factor: float) -> BicycleChange:
    """The rear body B (frame and rider) ``factor`` times heavier: its mass and inertias scaled alike."""
    names = ("m_B", "I_Bxx", "I_Byy", "I_Bzz", "I_Bxz")
    return BicycleChange(factors=tuple((n, float(factor)) for n in names))


@dataclass(frozen=True)
class Push:
    """A lateral force of ``force`` N (positive to the left) on the rear frame from ``time`` s after the
    start for ``duration`` s (rounded to whole control steps): an impulse of force * duration N s."""

    time: float
    force: float
    duration: float = 0.2

    def __post_init__(self) -> None:
        for name in ("time", "force", "duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"Push.{name} must be a finite number, got {v!r}")
        if self.time < 0.0:
            raise ValueError(f"Push.time must be >= 0 s, got {self.time!r}")
        if not self.duration > 0.0:
            raise ValueError(f"Push.duration must be > 0 s, got {self.duration!r}")


@dataclass(frozen=True)
class LateralPushes:
    """Pushes on the rear frame (horizontal, perpendicular to its heading, at B's centre of mass)."""

    pushes: tuple = ()

    def __post_init__(self) -> None:
        pushes = tuple(self.pushes)
        for i, p in enumerate(pushes):
            if not isinstance(p, Push):
                raise ValueError(f"LateralPushes.pushes[{i}] must be a Push, got {p!r}")
        object.__setattr__(self, "pushes", pushes)

    def force_at(self, t: float) -> float:
        """Sum of the forces (N) of the pushes active at time ``t`` (s)."""
        eps = 1e-9
        return float(sum(p.force for p in self.pushes if p.time - eps <= t < p.time + p.duration - eps))


@dataclass(frozen=True)
class StartChange:
    """The ride starts in a curve and/or at other speeds.

    curve_radius: m (> 0), an arc of ``curve_angle`` rad (turning ``curve_turn`` "left"/"right") put
    in front of the path, so the bicycle starts upright and straight right at a curve (None: no
    curve). speeds: m/s, replace the suite's speeds (None: keep them).
    """

    curve_radius: float | None = None
    curve_angle: float = math.pi / 2
    curve_turn: str = "left"
    speeds: tuple | None = None

    def __post_init__(self) -> None:
        from whipple_rl.evaluation.metrics import check_speed

        if self.curve_radius is not None and not (isinstance(self.curve_radius, (int, float)) and
                                                  math.isfinite(self.curve_radius) and self.curve_radius > 0):
            raise ValueError(f"StartChange.curve_radius must be > 0 m or None, got {self.curve_radius!r}")
        if not (isinstance(self.curve_angle, (int, float)) and math.isfinite(self.curve_angle) and self.curve_angle > 0):
            raise ValueError(f"StartChange.curve_angle must be > 0 rad, got {self.curve_angle!r}")
        if self.curve_turn not in ("left", "right"):
            raise ValueError(f"StartChange.curve_turn must be 'left' or 'right', got {self.curve_turn!r}")
        if self.speeds is not None:
            speeds = tuple(check_speed(v) for v in self.speeds)
            if not speeds:
                raise ValueError("StartChange.speeds must hold at least one speed (m/s) or be None")
            object.__setattr__(self, "speeds", speeds)

    def apply_path(self, path):
        if self.curve_radius is None:
            return path
        from whipple_rl.paths import Arc, Path

        r = self.curve_radius if self.curve_turn == "left" else -self.curve_radius
        return Path.from_elements((Arc(r, self.curve_angle),) + tuple(path.elements), start=path.start,
                                  heading=path.start_heading, closed=False)


CHANGE_TYPES = (ObservationNoise, ActionDelay, DriveChange, BicycleChange, LateralPushes, StartChange)


# ---------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    """What a ride changes from the nominal one: ``changes`` applied in order; ``name`` labels it.

    ``a + b`` is the scenario with both changes (the name joined with " + "). At most one
    ``StartChange``; a ``BicycleChange`` with a measured ``base`` must come before other bicycle
    changes (it replaces the whole parameter set).
    """

    changes: tuple = ()
    name: str = "nominal"
    params: BicycleParameters = field(init=False, repr=False, compare=False)
    config: SimulationConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        changes = tuple(self.changes)
        for i, c in enumerate(changes):
            if not isinstance(c, CHANGE_TYPES):
                raise ValueError(f"Scenario.changes[{i}] must be one of "
                                 f"{', '.join(t.__name__ for t in CHANGE_TYPES)}, got {c!r}")
        object.__setattr__(self, "changes", changes)
        starts = [c for c in changes if isinstance(c, StartChange)]
        if len(starts) > 1:
            raise ValueError("a Scenario takes at most one StartChange")
        bikes = [c for c in changes if isinstance(c, BicycleChange)]
        if any(b.base != "benchmark" for b in bikes[1:]):
            raise ValueError("a BicycleChange with a measured base must be the scenario's first bicycle change")
        params = BicycleParameters()
        drive = SteeringDrive()
        for c in changes:   # build once: an invalid bicycle or drive fails here, before any ride
            if isinstance(c, BicycleChange):
                params = c.apply(params)
            elif isinstance(c, DriveChange):
                drive = c.apply(drive)
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "config", SimulationConfig(drive=drive))

    def __add__(self, other: "Scenario") -> "Scenario":
        if not isinstance(other, Scenario):
            return NotImplemented
        names = [n for n in (self.name, other.name) if n != "nominal"]
        return Scenario(self.changes + other.changes, name=" + ".join(names) or "nominal")

    @property
    def start(self) -> StartChange | None:
        return next((c for c in self.changes if isinstance(c, StartChange)), None)

    def speeds(self, default: Sequence[float]) -> tuple:
        """The speeds (m/s) to ride: the StartChange's, else ``default``."""
        start = self.start
        return tuple(start.speeds) if start is not None and start.speeds is not None else tuple(default)

    def path(self, path):
        """The path to ride made from ``path`` (a curve in front of it with a StartChange)."""
        start = self.start
        return start.apply_path(path) if start is not None else path

    def wrap_policy(self, policy, sim=None, control_period: float = 0.05, rng: np.random.Generator | None = None):
        """``policy`` with the scenario's noise, delay and pushes (stateful: one per ride). Pushes need
        ``sim``, the ``BicycleSimulation`` of the env the ride runs in."""
        rng = np.random.default_rng(0) if rng is None else rng
        pushes = [p for c in self.changes if isinstance(c, LateralPushes) for p in c.pushes]
        for c in self.changes:
            if isinstance(c, (ObservationNoise, ActionDelay)):
                policy = c.wrap(policy, rng)
        if pushes:
            if sim is None:
                raise ValueError("a scenario with pushes needs the simulation (sim=env.base_env.sim)")
            policy = PushingPolicy(policy, sim, LateralPushes(tuple(pushes)), control_period)
        return policy

    def describe(self) -> dict[str, Any]:
        """JSON-ready description: the name and each change's fields."""
        return {"name": self.name,
                "changes": [dict(type=type(c).__name__, **_jsonable(dataclasses.asdict(c))) for c in self.changes]}


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    return obj
