"""Kinematics of the Whipple bicycle in minimal coordinates (numpy only, no Exudyn).

Frames (paper appendix A): G global, z up, ground z = 0, x forward and y to the left in the
reference configuration. T1 = Rot_z(yaw) Rot_x(roll) has its origin in the rear contact point P
and its z-axis through the rear hub. B = T1 Rot_y(theta_B) (theta_B: pitch of the rear body),
H = B Rot_y(-lambda) Rot_z(steer) Rot_y(lambda) (steering about the tilted axis),
R = B Rot_z(pi/2) Rot_x(theta_R), F = H Rot_z(pi/2) Rot_x(theta_F) (wheel frames: x = axle).
In the upright reference configuration B and H are parallel to G. Signs: positive roll leans to
the right (-y), positive steer turns the front wheel to the left (+y), positive wheel rates roll
forward. Angles in rad, lengths in m.

Minimal coordinates q (paper eq. 1): [x_P, y_P, yaw, roll, steer, theta_R, theta_F,
roll_rate, steer_rate, theta_F_rate].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .parameters import BicycleParameters

MINIMAL_COORDINATES: tuple[str, ...] = ("x_P", "y_P", "yaw", "roll", "steer", "theta_R",
                                        "theta_F", "roll_rate", "steer_rate", "theta_F_rate")

#: limits accepted by the mappings (rad): beyond them the bicycle geometry degenerates
ROLL_LIMIT = math.radians(80.0)
STEER_LIMIT = math.radians(100.0)

_EX = np.array([1.0, 0.0, 0.0])
_EY = np.array([0.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def zxy_angles(R: np.ndarray) -> tuple[float, float, float]:
    """Angles (a, b, c) with R = Rot_z(a) Rot_x(b) Rot_y(c), b in [-pi/2, pi/2]."""
    a = math.atan2(-R[0, 1], R[1, 1])
    b = math.asin(max(-1.0, min(1.0, R[2, 1])))
    c = math.atan2(-R[2, 0], R[2, 2])
    return a, b, c


@dataclass(frozen=True)
class Geometry:
    """Reference-configuration points (G frame, upright, P at the origin) derived from parameters.

    P1 rear hub, P2 point of the steering axis nearest to the front hub, P3 front hub,
    B0/H0 centres of mass of B and H, axis = unit steering axis (up, tilted backwards).
    """

    r_R: float
    r_F: float
    P1: np.ndarray
    P2: np.ndarray
    P3: np.ndarray
    B0: np.ndarray
    H0: np.ndarray
    axis: np.ndarray

    @property
    def d12(self) -> np.ndarray:
        return self.P2 - self.P1

    @property
    def d23(self) -> np.ndarray:
        return self.P3 - self.P2


@lru_cache(maxsize=32)
def geometry(params: BicycleParameters) -> Geometry:
    """Reference geometry of ``params`` in the simulation frame (cached per parameter set)."""
    lam = params.steer_axis_tilt
    axis = np.array([-math.sin(lam), 0.0, math.cos(lam)])
    S = np.array([params.wheelbase + params.trail, 0.0, 0.0])  # steering axis meets ground
    P3 = np.array([params.wheelbase, 0.0, params.r_F])
    P2 = S + float(np.dot(P3 - S, axis)) * axis
    g = Geometry(r_R=params.r_R, r_F=params.r_F,
                 P1=np.array([0.0, 0.0, params.r_R]), P2=P2, P3=P3,
                 B0=np.array([params.x_B, 0.0, -params.z_B]),
                 H0=np.array([params.x_H, 0.0, -params.z_H]), axis=axis)
    for arr in (g.P1, g.P2, g.P3, g.B0, g.H0, g.axis):
        arr.setflags(write=False)
    return g


def _default(params):
    return BicycleParameters() if params is None else params


# ---------------------------------------------------------------------------- poses
@dataclass
class Pose:
    """Positions (G, m) and rotation matrices (body -> G) of all bodies and key points."""

    P: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    P3: np.ndarray
    Q: np.ndarray
    r_B: np.ndarray
    r_H: np.ndarray
    R_T1: np.ndarray
    R_B: np.ndarray
    R_H: np.ndarray
    R_R: np.ndarray
    R_F: np.ndarray
    theta_B: float


def _front_contact(P3: np.ndarray, R_H: np.ndarray, r_F: float) -> np.ndarray:
    a = R_H[:, 1]  # front wheel axle in G
    f = -_EZ + a[2] * a
    return P3 + r_F * f / math.sqrt(f @ f)


def _chain(g: Geometry, yaw, roll, steer, theta_B, x=0.0, y=0.0):
    R_T1 = rot_z(yaw) @ rot_x(roll)
    R_B = R_T1 @ rot_y(theta_B)
    lam_rot = _steer_rotation(g, steer)
    R_H = R_B @ lam_rot
    P = np.array([x, y, 0.0])
    P1 = P + g.r_R * R_T1[:, 2]
    P2 = P1 + R_B @ g.d12
    P3 = P2 + R_H @ g.d23
    return P, R_T1, R_B, R_H, P1, P2, P3


def _steer_rotation(g: Geometry, steer: float) -> np.ndarray:
    """Rotation by ``steer`` about the steering axis (B frame): Rot_y(-lam) Rot_z(steer) Rot_y(lam)."""
    lam = math.atan2(-g.axis[0], g.axis[2])
    return rot_y(-lam) @ rot_z(steer) @ rot_y(lam)


def _contact_height(g: Geometry, roll: float, steer: float, theta_B: float) -> float:
    _, _, _, R_H, _, _, P3 = _chain(g, 0.0, roll, steer, theta_B)
    return float(_front_contact(P3, R_H, g.r_F)[2])


def _check_angles(roll: float, steer: float) -> None:
    if not math.isfinite(roll) or abs(roll) > ROLL_LIMIT:
        raise ValueError(f"roll must be finite with |roll| <= {ROLL_LIMIT:.4f} rad, got {roll!r}")
    if not math.isfinite(steer) or abs(steer) > STEER_LIMIT:
        raise ValueError(f"steer must be finite with |steer| <= {STEER_LIMIT:.4f} rad, got {steer!r}")


def pitch(roll: float, steer: float, params: BicycleParameters | None = None,
          tol: float = 1e-15, max_iter: int = 50) -> float:
    """Pitch theta_B (rad) of the rear body for which both wheels touch the ground (appendix C).

    Newton's method on the height of the front contact point, initial guess theta_B = 0.
    Raises ValueError (naming roll/steer) when no contact configuration is found.
    """
    roll, steer = float(roll), float(steer)
    _check_angles(roll, steer)
    g = geometry(_default(params))
    theta = 0.0
    h = 1e-7
    for _ in range(max_iter):
        z = _contact_height(g, roll, steer, theta)
        if abs(z) < tol:
            return theta
        dz = (_contact_height(g, roll, steer, theta + h) - _contact_height(g, roll, steer, theta - h)) / (2 * h)
        if dz == 0.0 or not math.isfinite(dz):
            break
        step = z / dz
        theta -= step
        if abs(step) < 1e-16:
            return theta
        if abs(theta) > 1.5:
            break
    z = _contact_height(g, roll, steer, theta)
    if abs(z) < 1e-12:
        return theta
    raise ValueError(f"pitch: no ground-contact configuration found for roll={roll!r}, steer={steer!r}")


def pose(yaw: float, roll: float, steer: float, theta_R: float = 0.0, theta_F: float = 0.0,
         x_P: float = 0.0, y_P: float = 0.0, params: BicycleParameters | None = None,
         theta_B: float | None = None) -> Pose:
    """Full pose of the bicycle from the positional minimal coordinates (appendix A.2)."""
    params = _default(params)
    g = geometry(params)
    if theta_B is None:
        theta_B = pitch(roll, steer, params)
    P, R_T1, R_B, R_H, P1, P2, P3 = _chain(g, yaw, roll, steer, theta_B, x_P, y_P)
    Q = _front_contact(P3, R_H, g.r_F)
    rz = rot_z(math.pi / 2)
    return Pose(P=P, P1=P1, P2=P2, P3=P3, Q=Q,
                r_B=P1 + R_B @ (g.B0 - g.P1), r_H=P2 + R_H @ (g.H0 - g.P2),
                R_T1=R_T1, R_B=R_B, R_H=R_H,
                R_R=R_B @ rz @ rot_x(theta_R), R_F=R_H @ rz @ rot_x(theta_F), theta_B=theta_B)


# ---------------------------------------------------------------------------- velocities
@dataclass
class BodyVelocities:
    """Velocities in G: COM velocity v_* (m/s) and angular velocity w_* (rad/s) per body.

    Also the dependent rates yaw_rate, theta_R_rate and theta_B_rate (rad/s).
    """

    v_R: np.ndarray
    v_B: np.ndarray
    v_H: np.ndarray
    v_F: np.ndarray
    w_R: np.ndarray
    w_B: np.ndarray
    w_H: np.ndarray
    w_F: np.ndarray
    yaw_rate: float
    theta_R_rate: float
    theta_B_rate: float


def _speed_columns(p: Pose, params: BicycleParameters):
    """Angular-velocity directions of R, B, H, F per generalised speed.

    Speeds u = [yaw_rate, theta_R_rate, theta_B_rate, roll_rate, steer_rate, theta_F_rate];
    returns arrays W[body] of shape (3, 6): w_body = W[body] @ u.
    """
    g = geometry(params)
    x_T1, y_T1 = p.R_T1[:, 0], p.R_T1[:, 1]
    e_s = p.R_B @ g.axis
    a_R = p.R_B[:, 1]
    a_F = p.R_H[:, 1]
    zero = np.zeros(3)
    common = [_EZ, zero, y_T1, x_T1, zero, zero]
    W_B = np.column_stack(common)
    W_R = W_B.copy()
    W_R[:, 1] = a_R
    W_H = W_B.copy()
    W_H[:, 4] = e_s
    W_F = W_H.copy()
    W_F[:, 5] = a_F
    return W_R, W_B, W_H, W_F


def _cross_cols(W: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Columns w_i x r for every column w_i of W (3, n)."""
    return np.cross(W.T, r).T


def body_velocities(p: Pose, roll_rate: float, steer_rate: float, theta_F_rate: float,
                    params: BicycleParameters | None = None) -> BodyVelocities:
    """Body velocities consistent with the joints and both no-slip contacts (appendix A.2).

    The dependent rates (yaw, rear wheel, pitch) follow from the front contact point of F
    having zero velocity; the rear contact holds by construction (hub velocity = w_R x (P1 - P)).
    """
    params = _default(params)
    W_R, W_B, W_H, W_F = _speed_columns(p, params)
    V_P1 = _cross_cols(W_R, p.P1 - p.P)
    V_P2 = V_P1 + _cross_cols(W_B, p.P2 - p.P1)
    V_P3 = V_P2 + _cross_cols(W_H, p.P3 - p.P2)
    V_Qmat = V_P3 + _cross_cols(W_F, p.Q - p.P3)  # material point of F at Q
    known = np.array([roll_rate, steer_rate, theta_F_rate], dtype=float)
    A = V_Qmat[:, :3]
    b = V_Qmat[:, 3:] @ known
    dep = np.linalg.solve(A, -b)
    u = np.concatenate([dep, known])
    V_B = V_P1 + _cross_cols(W_B, p.r_B - p.P1)
    V_H = V_P2 + _cross_cols(W_H, p.r_H - p.P2)
    return BodyVelocities(v_R=V_P1 @ u, v_B=V_B @ u, v_H=V_H @ u, v_F=V_P3 @ u,
                          w_R=W_R @ u, w_B=W_B @ u, w_H=W_H @ u, w_F=W_F @ u,
                          yaw_rate=float(u[0]), theta_R_rate=float(u[1]), theta_B_rate=float(u[2]))


# ---------------------------------------------------------------------------- public API
def front_contact_direction(roll: float, steer: float, params: BicycleParameters | None = None) -> float:
    """mu_1 (rad): direction of motion of the front contact point Q relative to T1 (appendix B).

    Evaluated with yaw = 0 and all other minimal coordinates zero. mu_1 is the first angle of
    R_GF' = Rot_z(mu_1) Rot_x(mu_2) Rot_y(mu_3), where F' is the front wheel frame with y along
    the axle and x in the rolling direction (the paper's F frame has x along the axle, i.e. it
    is F' turned by pi/2 about z); equivalently mu_1 = atan2(t_y, t_x) with t = axle x e_z.
    """
    p = pose(0.0, roll, steer, params=params)
    a = p.R_H[:, 1]
    return math.atan2(-a[0], a[1])


def contact_points(roll: float, steer: float, yaw: float = 0.0, x_P: float = 0.0, y_P: float = 0.0,
                   params: BicycleParameters | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rear and front contact points P and Q in G (each shape (3,), z = 0), in m."""
    p = pose(yaw, roll, steer, x_P=x_P, y_P=y_P, params=params)
    return p.P.copy(), p.Q.copy()


def wheelbase(roll: float, steer: float, params: BicycleParameters | None = None) -> float:
    """Wheelbase w = |r_PQ| (m) in the given configuration (appendix C)."""
    P, Q = contact_points(roll, steer, params=params)
    return float(np.linalg.norm(Q - P))


def validate_minimal(q) -> np.ndarray:
    """Check a minimal state: shape (10,), finite, roll/steer within limits. Returns float array."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (10,):
        raise ValueError(f"minimal state q must have shape (10,), got {arr.shape}")
    for name, value in zip(MINIMAL_COORDINATES, arr):
        if not math.isfinite(value):
            raise ValueError(f"minimal state coordinate {name} is not finite: {value!r}")
    if abs(arr[3]) > ROLL_LIMIT:
        raise ValueError(f"minimal state coordinate roll={arr[3]!r} outside +-{ROLL_LIMIT:.4f} rad")
    if abs(arr[4]) > STEER_LIMIT:
        raise ValueError(f"minimal state coordinate steer={arr[4]!r} outside +-{STEER_LIMIT:.4f} rad")
    return arr


def minimal_state(speed: float = 0.0, roll: float = 0.0, steer: float = 0.0, roll_rate: float = 0.0,
                  steer_rate: float = 0.0, x_P: float = 0.0, y_P: float = 0.0, yaw: float = 0.0,
                  theta_R: float = 0.0, theta_F: float = 0.0,
                  params: BicycleParameters | None = None) -> np.ndarray:
    """Minimal state q (10,) with theta_F_rate = speed / r_F (speed in m/s, forward positive)."""
    params = _default(params)
    q = np.array([x_P, y_P, yaw, roll, steer, theta_R, theta_F, roll_rate, steer_rate,
                  float(speed) / params.r_F], dtype=float)
    if not math.isfinite(float(speed)):
        raise ValueError(f"speed must be finite, got {speed!r}")
    return validate_minimal(q)
