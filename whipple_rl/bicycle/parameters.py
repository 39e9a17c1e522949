"""Parameters of the Whipple benchmark bicycle, the steering drive and the simulation.

Parameter values follow Meijaard et al. (2007), *benchmark frame*: x forward, y to the right,
z down, origin at the rear contact point P in the upright reference configuration. They are
stored exactly as published (so ``z_B = -0.9`` means 0.9 m above the ground) and converted
internally to the simulation frame G (x forward, y to the left, z up); the conversion flips the
sign of the y and z axes, so products of inertia ``I_xz`` change sign, diagonal terms do not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

#: Limit of the steering set angle (rad); set values outside +-STEER_SET_LIMIT are clipped.
STEER_SET_LIMIT: float = math.radians(70.0)


def _check_finite(obj, names):
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            raise ValueError(f"{type(obj).__name__}.{name} must be a finite number, got {value!r}")


def _check_positive(obj, names):
    for name in names:
        if not getattr(obj, name) > 0.0:
            raise ValueError(f"{type(obj).__name__}.{name} must be > 0, got {getattr(obj, name)!r}")


@dataclass(frozen=True)
class BicycleParameters:
    """Geometry and mass properties of the Whipple bicycle (SI units, benchmark frame).

    Lengths in m, angles in rad, masses in kg, inertias in kg m^2 about the body's centre of
    mass, with axes parallel to the benchmark frame (x forward, y right, z down).
    """

    wheelbase: float = 1.02          #: w, distance between the wheel contact points, upright
    trail: float = 0.08              #: c, trail
    steer_axis_tilt: float = math.pi / 10.0  #: lambda, steering axis tilt from vertical
    # rear wheel R
    r_R: float = 0.3
    m_R: float = 2.0
    I_Rxx: float = 0.0603            #: diametral inertia
    I_Ryy: float = 0.12              #: polar inertia (about the axle)
    # rear body B (frame + rider)
    x_B: float = 0.3
    z_B: float = -0.9
    m_B: float = 85.0
    I_Bxx: float = 9.2
    I_Byy: float = 11.0
    I_Bzz: float = 2.8
    I_Bxz: float = 2.4
    # handlebar and fork H
    x_H: float = 0.9
    z_H: float = -0.7
    m_H: float = 4.0
    I_Hxx: float = 0.05892
    I_Hyy: float = 0.06
    I_Hzz: float = 0.00708
    I_Hxz: float = -0.00756
    # front wheel F
    r_F: float = 0.35
    m_F: float = 3.0
    I_Fxx: float = 0.1405
    I_Fyy: float = 0.28

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self)]
        _check_finite(self, names)
        _check_positive(self, ["wheelbase", "r_R", "m_R", "I_Rxx", "I_Ryy", "m_B", "I_Bxx",
                               "I_Byy", "I_Bzz", "m_H", "I_Hxx", "I_Hyy", "I_Hzz", "r_F", "m_F",
                               "I_Fxx", "I_Fyy"])
        if not -math.pi / 2 < self.steer_axis_tilt < math.pi / 2:
            raise ValueError(f"BicycleParameters.steer_axis_tilt must lie in (-pi/2, pi/2), "
                             f"got {self.steer_axis_tilt!r}")
        for body in ("B", "H"):
            inertia = self.inertia_benchmark(body)
            if np.linalg.eigvalsh(inertia).min() <= 0.0:
                raise ValueError(f"BicycleParameters: inertia of body {body} (I_{body}xx, "
                                 f"I_{body}yy, I_{body}zz, I_{body}xz) is not positive definite")
        if not self.trail > 0.0:
            raise ValueError(f"BicycleParameters.trail must be > 0 (the front contact point behind the point "
                             f"where the steering axis meets the ground), got {self.trail!r}")
        if not self.trail < self.wheelbase:
            raise ValueError(f"BicycleParameters.trail must be < wheelbase ({self.wheelbase!r} m), got {self.trail!r}")
        if not self.z_B < 0.0:
            raise ValueError(f"BicycleParameters.z_B must be < 0 (above the ground, z down), got {self.z_B!r}")
        if not self.z_H < 0.0:
            raise ValueError(f"BicycleParameters.z_H must be < 0 (above the ground, z down), got {self.z_H!r}")

    # ------------------------------------------------------------------ derived quantities
    def inertia_benchmark(self, body: str) -> np.ndarray:
        """3x3 inertia tensor of body 'B' or 'H' in the benchmark frame (kg m^2)."""
        xx, yy, zz, xz = (getattr(self, f"I_{body}{s}") for s in ("xx", "yy", "zz", "xz"))
        return np.array([[xx, 0.0, xz], [0.0, yy, 0.0], [xz, 0.0, zz]])

    def inertia_sim(self, body: str) -> np.ndarray:
        """3x3 inertia tensor about the COM in the body frame of the simulation (kg m^2).

        B and H: axes of G in the reference configuration (x forward, y left, z up).
        R and F: x along the wheel axle (pointing left), y forward, z up in the reference.
        """
        if body in ("B", "H"):
            flip = np.diag([1.0, -1.0, -1.0])
            return flip @ self.inertia_benchmark(body) @ flip
        if body == "R":
            return np.diag([self.I_Ryy, self.I_Rxx, self.I_Rxx])
        if body == "F":
            return np.diag([self.I_Fyy, self.I_Fxx, self.I_Fxx])
        raise ValueError(f"unknown body {body!r}; expected one of 'R', 'B', 'H', 'F'")

    def mass(self, body: str) -> float:
        """Mass (kg) of body 'R', 'B', 'H' or 'F'."""
        if body not in ("R", "B", "H", "F"):
            raise ValueError(f"unknown body {body!r}; expected one of 'R', 'B', 'H', 'F'")
        return float(getattr(self, f"m_{body}"))

    def fork_offset_point_height(self) -> float:
        """Height (m) of the point on the steering axis closest to the front hub, upright."""
        lam = self.steer_axis_tilt
        e = np.array([-math.sin(lam), 0.0, math.cos(lam)])
        s = np.array([self.wheelbase + self.trail, 0.0, 0.0])
        p3 = np.array([self.wheelbase, 0.0, self.r_F])
        return float((s + np.dot(p3 - s, e) * e)[2])

    @property
    def fork_offset(self) -> float:
        """Perpendicular distance (m) of the front hub from the steering axis (positive: ahead)."""
        lam = self.steer_axis_tilt
        return self.r_F * math.sin(lam) - self.trail * math.cos(lam)


@dataclass(frozen=True)
class SteeringDrive:
    """PD steering drive between B and H about the steering axis.

    tau = P (delta - delta_set) + D d(delta)/dt acts on H (restoring); P in Nm/rad, D in Nms/rad;
    with ``torque_limit`` (N m) tau is clipped to +-torque_limit (a weak steering motor).
    ``SteeringDrive(P=0, D=0)`` (or ``enabled=False``) is the uncontrolled bicycle.
    """

    P: float = 9.0
    D: float = 1.6
    enabled: bool = True
    #: largest |tau| the drive delivers (N m); None: unlimited. A limit clips the PD torque above.
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        _check_finite(self, ["P", "D"])
        if self.P < 0.0:
            raise ValueError(f"SteeringDrive.P must be >= 0, got {self.P!r}")
        if self.D < 0.0:
            raise ValueError(f"SteeringDrive.D must be >= 0, got {self.D!r}")
        if self.torque_limit is not None:
            _check_finite(self, ["torque_limit"])
            if not self.torque_limit > 0.0:
                raise ValueError(f"SteeringDrive.torque_limit must be > 0 N m or None, got {self.torque_limit!r}")


@dataclass(frozen=True)
class SimulationConfig:
    """Time integration settings. Control period = step_size * steps_per_control (s).

    The solver is Exudyn's generalised-alpha (``MainSolverImplicitSecondOrder``), initialised at
    each reset and continued from one control step to the next.
    """

    step_size: float = 0.005          #: s, integration step
    steps_per_control: int = 10       #: integration steps per control step
    drive: SteeringDrive = field(default_factory=SteeringDrive)
    gravity: float = 9.81             #: m/s^2, acts along -z of G
    spectral_radius: float = 0.8      #: generalised-alpha rho_infinity in [0, 1] (see docs/bicycle.md)
    modified_newton: bool = True      #: reuse the Jacobian within a control step
    newton_relative_tolerance: float = 1e-6
    newton_absolute_tolerance: float = 1e-10
    newton_max_iterations: int = 25
    jacobian_update_per_step: bool = False  #: modified Newton: new Jacobian at every integration step
    index2_constraints: bool = False  #: generalised-alpha with index-2 constraints (Exudyn option)
    adaptive_step: bool = True        #: let Exudyn halve the step when Newton fails
    min_step_fraction: float = 1.0 / 64.0  #: smallest adaptive step = step_size * this (bounds a control step's cost)
    node_type: str = "EP"             #: rigid body nodes: "EP" (Euler parameters) or "RotVecLG" (Lie group)

    def __post_init__(self) -> None:
        _check_finite(self, ["step_size", "gravity", "spectral_radius", "newton_relative_tolerance",
                             "newton_absolute_tolerance", "min_step_fraction"])
        _check_positive(self, ["step_size", "newton_relative_tolerance", "newton_absolute_tolerance",
                               "min_step_fraction"])
        if self.min_step_fraction > 1.0:
            raise ValueError(f"SimulationConfig.min_step_fraction must be <= 1, got {self.min_step_fraction!r}")
        if not isinstance(self.steps_per_control, int) or self.steps_per_control < 1:
            raise ValueError(f"SimulationConfig.steps_per_control must be an int >= 1, got {self.steps_per_control!r}")
        if not isinstance(self.newton_max_iterations, int) or self.newton_max_iterations < 1:
            raise ValueError(f"SimulationConfig.newton_max_iterations must be an int >= 1, "
                             f"got {self.newton_max_iterations!r}")
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ValueError(f"SimulationConfig.spectral_radius must lie in [0, 1], got {self.spectral_radius!r}")
        if self.node_type not in ("EP", "RotVecLG"):
            raise ValueError(f"SimulationConfig.node_type must be 'EP' or 'RotVecLG', got {self.node_type!r}")
        if not isinstance(self.drive, SteeringDrive):
            raise ValueError(f"SimulationConfig.drive must be a SteeringDrive, got {self.drive!r}")

    @property
    def control_period(self) -> float:
        """Duration of one control step (s)."""
        return self.step_size * self.steps_per_control
