"""Domain randomisation for training: every training ride on a bicycle drawn from ranges.

``DomainRandomization`` holds the ranges (plain data, JSON-ready with ``to_dict``); ``draw(rng)``
gives one ride's changes as the scenario data of ``whipple_rl.scenarios`` (``BicycleChange``,
``DriveChange``, ``LateralPushes``) and a noise scale. In each collector worker, ``RandomizeRides``
(a transform) draws before every reset and hands the draw to the base env
(``WhippleBicycleEnv.set_bicycle``) and to the worker's ``SensorNoise``. Validation rides stay
nominal. ``whipple-rl train --randomize default`` uses ``PRESETS["default"]`` (``bicycle-drive``: its
bicycle and drive ranges alone).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import Transform

from whipple_rl.scenarios import BicycleChange, DriveChange, LateralPushes, Push

#: the rear body B's (frame and rider's) mass and inertias, scaled together by the mass factor
REAR_BODY = ("m_B", "I_Bxx", "I_Byy", "I_Bzz", "I_Bxz")
DRAW_STREAM = 0x0D0E   #: mixed into the draws' seed (numpy SeedSequence entropy)
PUSH_HORIZON = 120.0   #: s, pushes are drawn over this much of a ride (two 60 s episode windows)


def _range(name: str, value, low: float = 0.0, strict: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"DomainRandomization.{name} must be a pair (low, high), got {value!r}") from None
    ok = math.isfinite(lo) and math.isfinite(hi) and lo <= hi and (lo > low if strict else lo >= low)
    if not ok:
        bound = f"> {low}" if strict else f">= {low}"
        raise ValueError(f"DomainRandomization.{name} must be finite with {bound} low <= high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class RideDraw:
    """One ride's changes: ``bicycle`` and ``drive`` applied to the env's nominal ones, ``pushes``,
    and ``noise_scale`` (a factor on the sensor standard deviations)."""

    bicycle: BicycleChange
    drive: DriveChange
    pushes: LateralPushes
    noise_scale: float


@dataclass(frozen=True)
class DomainRandomization:
    """Ranges each training ride's perturbations are drawn from (uniformly, one draw per reset).

    mass_factor: factor on the rear body's (frame and rider) mass and inertias; trail_factor: on the
    trail; p_factor, d_factor: on the steering drive's P (N m/rad) and D (N m s/rad) gains;
    noise_scale: factor on ``whipple_rl.scenarios.SENSOR_STD`` (Gaussian noise on the observation,
    fresh each step); push_rate: lateral pushes per second of riding (1/s, exponential gaps; 0:
    none), push_impulse: their impulse in N s (either side, equally likely), push_duration: s.
    (1, 1) keeps a quantity nominal. nominal_fraction: the share of rides (in [0, 1)) that are left
    wholly nominal (benchmark bicycle and drive, no noise, no pushes); the others are drawn from the
    ranges.
    """

    mass_factor: tuple = (1.0, 1.0)
    trail_factor: tuple = (1.0, 1.0)
    p_factor: tuple = (1.0, 1.0)
    d_factor: tuple = (1.0, 1.0)
    noise_scale: tuple = (0.0, 0.0)
    push_rate: float = 0.0
    push_impulse: tuple = (0.0, 0.0)
    push_duration: float = 0.2
    nominal_fraction: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass_factor", "trail_factor", "p_factor", "d_factor"):
            object.__setattr__(self, name, _range(name, getattr(self, name), strict=True))
        for name in ("noise_scale", "push_impulse"):
            object.__setattr__(self, name, _range(name, getattr(self, name)))
        for name in ("push_rate", "push_duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise ValueError(f"DomainRandomization.{name} must be a finite number >= 0, got {v!r}")
        if not self.push_duration > 0:
            raise ValueError(f"DomainRandomization.push_duration must be > 0 s, got {self.push_duration!r}")
        f = self.nominal_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= f < 1.0:
            raise ValueError(f"DomainRandomization.nominal_fraction must be a number in [0, 1), got {f!r}")
        for i in (0, 1):   # the extreme bicycles must be valid (ValueError from BicycleParameters)
            self._bicycle(self.mass_factor[i], self.trail_factor[i])

    @staticmethod
    def _bicycle(mass: float, trail: float) -> BicycleChange:
        return BicycleChange(factors=tuple((n, mass) for n in REAR_BODY) + (("trail", trail),))

    def draw(self, rng: np.random.Generator) -> RideDraw:
        """One ride's changes, drawn with ``rng`` (the same generator state gives the same draw).
        With ``nominal_fraction`` > 0 a first number decides whether the ride stays nominal."""
        def u(r: tuple) -> float:
            return float(rng.uniform(*r))

        if self.nominal_fraction > 0 and rng.random() < self.nominal_fraction:
            return RideDraw(BicycleChange(), DriveChange(), LateralPushes(()), 0.0)

        bicycle = self._bicycle(u(self.mass_factor), u(self.trail_factor))
        drive = DriveChange(p_factor=u(self.p_factor), d_factor=u(self.d_factor))
        noise = u(self.noise_scale)
        pushes, t = [], 0.0
        while self.push_rate > 0:
            t += float(rng.exponential(1.0 / self.push_rate))
            if t >= PUSH_HORIZON:
                break
            force = u(self.push_impulse) / self.push_duration * (1.0 if rng.random() < 0.5 else -1.0)
            pushes.append(Push(time=t, force=force, duration=self.push_duration))
        return RideDraw(bicycle, drive, LateralPushes(tuple(pushes)), noise)

    def changes_bicycle(self) -> bool:
        """Whether a draw can change the bicycle, its drive or push it (not only the noise)."""
        ones = (1.0, 1.0)
        return (self.push_rate > 0 and self.push_impulse[1] > 0) or any(
            getattr(self, n) != ones for n in ("mass_factor", "trail_factor", "p_factor", "d_factor"))

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> "DomainRandomization":
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise ValueError(f"DomainRandomization: unknown field {unknown[0]!r}; valid: {', '.join(names)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


#: named sets of ranges (``whipple-rl train --randomize NAME``)
_DEFAULT = DomainRandomization(mass_factor=(0.8, 1.3), trail_factor=(0.75, 1.25), p_factor=(0.5, 1.5),
                               d_factor=(0.5, 1.5), noise_scale=(0.0, 4.0), push_rate=0.1, push_impulse=(0.0, 80.0))
PRESETS: dict[str, DomainRandomization] = {
    "default": _DEFAULT,
    # the bicycle and steering-drive ranges of "default", without sensor noise and pushes
    "bicycle-drive": dataclasses.replace(_DEFAULT, noise_scale=(0.0, 0.0), push_rate=0.0, push_impulse=(0.0, 0.0)),
}


def randomization_from_spec(spec: str | None) -> DomainRandomization | None:
    """``"none"`` (or None) -> None; a name of ``PRESETS``; or a JSON file of ``DomainRandomization``
    fields (``{"mass_factor": [0.9, 1.2], "push_rate": 0.05, ...}``)."""
    if spec is None or spec == "none":
        return None
    if spec in PRESETS:
        return PRESETS[spec]
    path = Path(spec)
    if path.suffix.lower() != ".json" or not path.is_file():
        raise ValueError(f"--randomize must be none, {', '.join(PRESETS)} or an existing .json file, got {spec!r}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"--randomize {spec}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--randomize {spec}: the file must hold an object of DomainRandomization fields")
    return DomainRandomization.from_dict(data)


class RandomizeRides(Transform):
    """Before every reset, draws the next ride's changes from ``randomization`` and applies them:
    the bicycle, drive and pushes through the base env's ``set_bicycle`` (relative to the bicycle
    it was made with), the noise scale to ``noise`` (a ``SensorNoise`` of the same env, or None).
    ``seed`` seeds the draws (reproducible per worker seed)."""

    def __init__(self, randomization: DomainRandomization, seed: int | None = None, noise=None):
        super().__init__()
        self.randomization = randomization
        # a stream of its own: the env's reset generator may have the same seed
        self.rng = np.random.default_rng(None if seed is None else [DRAW_STREAM, int(seed)])
        self.noise = noise
        self.nominal = None   # (params, drive) of the base env, read at the first reset
        self.last_draw: RideDraw | None = None

    def _base_env(self):
        env = self.container
        while isinstance(env, TransformedEnv):
            env = env.base_env
        return env

    def _reset_env_preprocess(self, tensordict):
        draw = self.randomization.draw(self.rng)
        self.last_draw = draw
        if self.noise is not None:
            self.noise.scale = draw.noise_scale
        if self.randomization.changes_bicycle():
            env = self._base_env()
            if not hasattr(env, "set_bicycle"):
                raise ValueError(f"this randomization changes the bicycle, but {type(env).__name__} has no "
                                 "set_bicycle (use WhippleBicycleEnv, or randomize only noise_scale)")
            if self.nominal is None:
                self.nominal = (env.params, env.config.drive)
            env.set_bicycle(draw.bicycle.apply(self.nominal[0]), draw.drive.apply(self.nominal[1]),
                            draw.pushes if draw.pushes.pushes else None)
        return tensordict

    def _reset(self, tensordict, tensordict_reset):
        return tensordict_reset
