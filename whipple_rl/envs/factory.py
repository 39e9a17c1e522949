"""``make_env``: the fully transformed env for one of the paper's settings."""
from __future__ import annotations

from typing import Optional

from torchrl.envs import Compose, TransformedEnv

from ..settings import Settings, get_settings
from ..transforms import KeepKeys, ObservationVector, PathFollowingReward, PathPreview, YawUnitVector
from ..transforms.relative import PathRelativeState
from .env import BASE_KEYS, ETA_ROLL, ETA_Y, WhippleBicycleEnv


def make_transforms(settings: "str | Settings" = "prop", eta_y: float = ETA_Y, eta_roll: float = ETA_ROLL) -> Compose:
    """The transforms of ``settings``: [YawUnitVector], PathPreview, PathFollowingReward, ObservationVector;
    for the path-relative observation (``rel``) PathRelativeState ("q_rel") instead of YawUnitVector, and
    with ``curvature_ahead`` (``relcurv``) PathPreview also writes the curvature ahead ("kappa_P")."""
    s = get_settings(settings)
    relative = s.observation == "relative"
    transforms = []
    if s.yaw_unit_vector and not relative:
        transforms.append(YawUnitVector("q", "q_prime"))
    curvature_key = "kappa_P" if s.curvature_ahead else None
    transforms.append(PathPreview(n=4, spacing=s.preview_spacing, curvature_key=curvature_key))
    if relative:
        transforms.append(PathRelativeState("q_rel"))
    transforms.append(PathFollowingReward(distance=s.distance, shape=s.reward_shape, chi1=s.chi1,
                                          eta_y=eta_y, eta_roll=eta_roll, roll_rate_weight=s.roll_rate_weight))
    state = "q_rel" if relative else "q_prime" if s.yaw_unit_vector else "q"
    transforms.append(ObservationVector([state, "t_P"] + ([curvature_key] if curvature_key else []), "observation"))
    return Compose(*transforms)


#: The keys a trainer needs (``make_env(..., keys=TRAINING_KEYS)``): the observation, the distance t0
#: of the validation error, the episode-window counters and the failure flag (plus reward and dones).
TRAINING_KEYS = ("observation", "t0", "ride_step", "window_step", "window_end", "window_full",
                 "full_windows", "solver_failed")


def make_env(settings: "str | Settings" = "prop", seed: Optional[int] = None, path=None,
             speed: Optional[float] = None, keys=None, **overrides) -> TransformedEnv:
    """The Whipple bicycle env with the transforms of ``settings`` (``whipple_rl.settings.SETTINGS``).

    ``keys``: None keeps every key (docs/environment.md); a sequence (e.g. ``TRAINING_KEYS``) keeps
    only those (and reward and the done flags), which makes ParallelEnv and collector copies cheaper.
    ``path``, ``speed`` and ``overrides`` (initial_state, max_episode_steps, ranges, params, config,
    eta_y, eta_roll, n_max, n_min, device) go to ``WhippleBicycleEnv``. ``env.settings`` is the Settings.
    The result's "observation" is the paper's state vector (16 values, 15 for alt1), or for "rel" the
    path-relative state (12 values, 17 for "relcurv" and "relrate", ``whipple_rl.settings.feature_names``).
    """
    s = get_settings(settings)
    base_keys = None
    if keys is not None:
        keys = tuple(keys)
        # the base env emits what the transforms read and what was asked for; KeepKeys drops the rest
        needed = {"q", "rear_contact", "speed", "path_s", "t0_rear" if s.distance == "rear" else "t0_front"}
        base_keys = [k for k in BASE_KEYS if k in needed or k in keys]
    base = WhippleBicycleEnv(path=path, speed=speed, seed=seed, keys=base_keys, **overrides)
    transforms = make_transforms(s, eta_y=base.eta_y, eta_roll=base.eta_roll)
    if keys is not None:
        transforms.append(KeepKeys(keys))
    env = TransformedEnv(base, transforms)
    env.settings = s
    return env
