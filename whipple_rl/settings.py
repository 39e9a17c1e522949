"""The paper's investigated settings for the RL framework (Table 6), and the path-relative ``rel``, as data.

Each setting differs from the proposed one (``prop``) in a single parameter:

======== ====== ============ ============ ========== ===== =========
settings q / q'  preview ds   t0           rho_y      chi1  algorithm
======== ====== ============ ============ ========== ===== =========
prop     q'     v * 0.4 s    d(P, P_P0)   linear     1     SAC
alt1     q      v * 0.4 s    d(P, P_P0)   linear     1     SAC
alt2     q'     2 m          d(P, P_P0)   linear     1     SAC
alt3     q'     v * 0.4 s    d(Q, P_Q0)   linear     1     SAC
alt4     q'     v * 0.4 s    d(P, P_P0)   gaussian   1     SAC
alt5     q'     v * 0.4 s    d(P, P_P0)   linear     0.5   SAC
rel      (rel)  v * 0.4 s    d(P, P_P0)   linear     1     SAC
relsharp (rel)  v * 0.4 s    d(P, P_P0)   sharp      1     SAC
relcurv  rel+κ  v * 0.4 s    d(P, P_P0)   sharp      1     SAC
relrate  rel+κ  v * 0.4 s    d(P, P_P0)   sharp      1     SAC  (+ roll-rate part, weight 0.2)
======== ====== ============ ============ ========== ===== =========

``rel`` (not in the paper) observes only what the task depends on: roll, steer, their rates, the
speed, the heading error and the signed lateral offset relative to the path at P_P0, and t_P
(``REL_NAMES``); no position, global yaw or wheel angle. ``relsharp`` is ``rel`` with the "sharp"
reward (``whipple_rl.transforms.reward.rho_y``), which pays for centimetres near the path.
``relcurv`` is ``relsharp`` that also observes the curvature ahead: the path's signed curvature at the
five preview points (``curvature_names``). ``relrate`` is ``relcurv`` whose reward also pays for a
small roll rate (``roll_rate_weight``; the paper's discussion suggests a roll-rate part in place of
the roll part of eq. 7): an undamped lean oscillation costs reward before it moves the bicycle off
the path. The six rows of the paper are unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

#: Preview time constant of the velocity-scaled preview distance, ds = v * PREVIEW_TIME (s).
PREVIEW_TIME = 0.4
#: Number of preview points n_prev (t_P has n_prev + 1 entries).
N_PREVIEW = 4

Spacing = Union[str, float]
#: observation layouts: the paper's state vector (eq. 3) or the path-relative one of ``rel``
OBSERVATIONS = ("paper", "relative")
#: shapes of the path part of the reward (``whipple_rl.transforms.reward.rho_y``)
REWARD_SHAPES = ("linear", "gaussian", "sharp")


@dataclass(frozen=True)
class Settings:
    """One row of the paper's Table 6.

    name: settings name ("prop", "alt1" .. "alt5").
    yaw_unit_vector: True for q' (yaw as [cos, sin], eq. 2), False for q (yaw angle in rad).
    preview_spacing: "velocity" (ds = v * 0.4 s) or a constant preview distance in m.
    distance: "rear" (t0 = d(P, P_P0)) or "front" (t0 = d(Q, P_Q0)).
    reward_shape: "linear" (eq. 5), "gaussian" (eq. 6) or "sharp" (not in the paper: the mean of
        the linear shape and exp(-t0 / 0.2 m)).
    chi1: weight of the path part rho_y; chi2 = 1 - chi1 weights the roll part (eq. 4).
    algorithm: RL algorithm name.
    observation: "paper" (q or q', then t_P: eq. 3) or "relative" (``REL_NAMES``, then t_P: the
        path-relative state of ``rel``; ``yaw_unit_vector`` then plays no part).
    curvature_ahead: True (observation "relative" only) appends kappa_P0 .. kappa_Pn, the path's
        signed curvature (1/m, > 0 turning left) at the preview points P_P0 .. P_Pn, after t_P.
    roll_rate_weight: weight w in [0, 1) of the roll-rate part (not in the paper): the reward is
        (1 - w) (chi1 rho_y + chi2 rho_roll) + w rho_roll_rate, rho_roll_rate = (eta - |roll rate|) / eta
        clipped to [0, 1], eta = ``whipple_rl.transforms.reward.ETA_ROLL_RATE`` (1 rad/s); 0 (the
        paper's reward) by default.
    """

    name: str
    yaw_unit_vector: bool = True
    preview_spacing: Spacing = "velocity"
    distance: str = "rear"
    reward_shape: str = "linear"
    chi1: float = 1.0
    algorithm: str = "SAC"
    observation: str = "paper"
    curvature_ahead: bool = False
    roll_rate_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got {self.observation!r}")
        if self.curvature_ahead not in (True, False):
            raise ValueError(f"curvature_ahead must be True or False, got {self.curvature_ahead!r}")
        if self.curvature_ahead and self.observation != "relative":
            raise ValueError("curvature_ahead needs observation 'relative' (the paper's state vector stays as "
                             "published)")
        if not (self.preview_spacing == "velocity" or (
                isinstance(self.preview_spacing, (int, float)) and not isinstance(self.preview_spacing, bool)
                and self.preview_spacing > 0)):
            raise ValueError(f"preview_spacing must be 'velocity' or a positive distance in m, "
                             f"got {self.preview_spacing!r}")
        if self.distance not in ("rear", "front"):
            raise ValueError(f"distance must be 'rear' or 'front', got {self.distance!r}")
        if self.reward_shape not in REWARD_SHAPES:
            raise ValueError(f"reward_shape must be one of {', '.join(REWARD_SHAPES)}, got {self.reward_shape!r}")
        if not 0.0 <= float(self.chi1) <= 1.0:
            raise ValueError(f"chi1 must be in [0, 1], got {self.chi1!r}")
        if isinstance(self.roll_rate_weight, bool) or not 0.0 <= float(self.roll_rate_weight) < 1.0:
            raise ValueError(f"roll_rate_weight must be a number in [0, 1), got {self.roll_rate_weight!r}")

    @property
    def chi2(self) -> float:
        """Weight of the roll part rho_roll (chi1 + chi2 = 1)."""
        return 1.0 - float(self.chi1)

    @property
    def n_obs(self) -> int:
        """Length of the observation vector: 11 + 5 with q', 10 + 5 with q, 7 + 5 for "relative"
        (7 + 5 + 5 with ``curvature_ahead``)."""
        return len(feature_names(self))


SETTINGS: dict[str, Settings] = {
    "prop": Settings("prop"),
    "alt1": Settings("alt1", yaw_unit_vector=False),
    "alt2": Settings("alt2", preview_spacing=2.0),
    "alt3": Settings("alt3", distance="front"),
    "alt4": Settings("alt4", reward_shape="gaussian"),
    "alt5": Settings("alt5", chi1=0.5),
    "rel": Settings("rel", observation="relative"),
    "relsharp": Settings("relsharp", observation="relative", reward_shape="sharp"),
    "relcurv": Settings("relcurv", observation="relative", reward_shape="sharp", curvature_ahead=True),
    "relrate": Settings("relrate", observation="relative", reward_shape="sharp", curvature_ahead=True,
                        roll_rate_weight=0.2),
}
#: the six settings of the paper's Table 6 (kept exactly as published, for reproduction)
PAPER_SETTINGS = ("prop", "alt1", "alt2", "alt3", "alt4", "alt5")


def get_settings(name: "str | Settings") -> Settings:
    """The settings called ``name`` (a Settings instance is returned unchanged)."""
    if isinstance(name, Settings):
        return name
    try:
        return SETTINGS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown settings {name!r}; valid settings: {', '.join(SETTINGS)}") from None


Q_NAMES = ("x_P", "y_P", "yaw", "roll", "steer", "theta_R", "theta_F", "roll_rate", "steer_rate",
           "theta_F_rate")
Q_PRIME_NAMES = ("x_P", "y_P", "yaw_x", "yaw_y", "roll", "steer", "theta_R", "theta_F", "roll_rate",
                 "steer_rate", "theta_F_rate")
#: the path-relative state of ``rel`` (before t_P): roll, steer (rad), their rates (rad/s), the speed
#: r_F * theta_F_rate (m/s), the heading error (yaw minus the path's heading at P_P0, wrapped to
#: (-pi, pi], rad) and the lateral offset of P from the path (m, > 0 = left of the path tangent)
REL_NAMES = ("roll", "steer", "roll_rate", "steer_rate", "speed", "heading_error", "lateral_offset")


def preview_names(n: int = N_PREVIEW) -> list[str]:
    """Names of the preview entries t_P0 .. t_Pn."""
    return [f"t_P{i}" for i in range(n + 1)]


def curvature_names(n: int = N_PREVIEW) -> list[str]:
    """Names of the curvature-ahead entries kappa_P0 .. kappa_Pn (``Settings.curvature_ahead``)."""
    return [f"kappa_P{i}" for i in range(n + 1)]


def feature_names(settings: "str | Settings") -> list[str]:
    """Names of the observation entries in order: q (or q', the paper's order) or ``REL_NAMES``
    (observation "relative"), then t_P, then kappa_P with ``curvature_ahead``."""
    s = get_settings(settings)
    if s.observation == "relative":
        return list(REL_NAMES) + preview_names() + (curvature_names() if s.curvature_ahead else [])
    return list(Q_PRIME_NAMES if s.yaw_unit_vector else Q_NAMES) + preview_names()


#: features that change sign under the mirror image in the global x-z plane (y -> -y): lateral
#: position, yaw (angle or its sine), roll, steer and their rates, the signed preview distances, and
#: the heading error and lateral offset relative to the path and the path's curvature ahead (the
#: mirrored path turns the other way).
#: The bicycle is symmetric about its own x-z plane, so a mirrored ride with the negated steering set
#: angle is a ride of the same bicycle (whipple_rl.evaluation.symmetry, trainers.augment).
MIRROR_ODD_FEATURES = frozenset({"y_P", "yaw", "yaw_y", "roll", "steer", "roll_rate", "steer_rate",
                                 "heading_error", "lateral_offset"} | set(preview_names())
                                | set(curvature_names()))
#: features that the mirror image keeps: x position, cos yaw, wheel angles, the front wheel rate and speed
MIRROR_EVEN_FEATURES = frozenset({"x_P", "yaw_x", "theta_R", "theta_F", "theta_F_rate", "speed"})


def mirror_signs_for(names) -> list[float]:
    """Per feature name: -1.0 where the mirror image (y -> -y) negates it, +1.0 where it keeps it.

    ``ValueError`` naming any feature whose mirror image is not known (e.g. a user's own feature).
    """
    names = [str(n) for n in names]
    unknown = [n for n in names if n not in MIRROR_ODD_FEATURES and n not in MIRROR_EVEN_FEATURES]
    if unknown:
        raise ValueError(f"cannot mirror features {unknown}: known are {sorted(MIRROR_ODD_FEATURES)} "
                         f"(sign flips) and {sorted(MIRROR_EVEN_FEATURES)} (unchanged)")
    return [-1.0 if n in MIRROR_ODD_FEATURES else 1.0 for n in names]


def mirror_signs(settings: "str | Settings") -> list[float]:
    """``mirror_signs_for`` the observation of ``settings``: the mirrored observation is
    ``obs * mirror_signs(s)``, the mirrored action ``-action``."""
    return mirror_signs_for(feature_names(settings))
