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

``BicycleChange``, ``DriveChange``, ``Push``, ``LateralPushes``, ``SENSOR_STD`` and ``sensor_std``
are defined in ``whipple_rl.scenarios`` (training draws them too) and re-exported here.
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from whipple_rl.bicycle.parameters import BicycleParameters, SimulationConfig, SteeringDrive
# the plain changes live one layer lower (training draws them too); re-exported here
from whipple_rl.scenarios import (MEASURED_BICYCLES, SENSOR_STD, BicycleChange, DriveChange, LateralPushes,
                                  Push, _pairs, heavier_rider, sensor_std)

__all__ = ["ActionDelay", "BicycleChange", "DriveChange", "LateralPushes", "MEASURED_BICYCLES",
           "ObservationNoise", "Push", "Scenario", "StartChange", "SENSOR_STD", "sensor_std",
           "heavier_rider"]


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
