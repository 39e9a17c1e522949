"""Plain data of the changes to a ride: other bicycle parameters, drive gains, pushes, sensor noise.

The lowest layer of the robustness scenarios (``whipple_rl.evaluation.scenarios`` builds its
``Scenario`` of these and re-exports them) and of domain randomisation in training
(``whipple_rl.trainers.randomization`` draws them): it imports only ``whipple_rl.bicycle``.

- :class:`BicycleChange`: other bicycle parameters (a measured bicycle, factors, values);
- :class:`DriveChange`: the steering drive's P and D gains scaled, optionally a torque limit;
- :class:`Push`, :class:`LateralPushes`: lateral force impulses on the rear frame at given moments;
- ``SENSOR_STD`` / :func:`sensor_std`: standard deviations (SI) of observation noise per feature.

Every change checks its values when it is made (``ValueError``). The measured bicycles
(``MEASURED_BICYCLES``) are the benchmark-parameter sets with the rigid rider "Jason" from Moore
(2012), *Human control of a bicycle*, PhD dissertation, University of California, Davis, as
distributed in the ``parameters/`` folder of Moore's HumanControl repository (generated with the
BicycleParameters package).
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

from whipple_rl.bicycle.parameters import BicycleParameters, SteeringDrive

__all__ = ["BicycleChange", "DriveChange", "LateralPushes", "MEASURED_BICYCLES", "Push", "SENSOR_STD",
           "heavier_rider", "sensor_std"]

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
                (re.compile(r"^kappa_P\d+$"), 0.0),              # 1/m, the path's curvature: from the map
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
