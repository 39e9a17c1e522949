"""``make_env``: the fully transformed env for one of the paper's settings."""
from __future__ import annotations

from typing import Optional

from torchrl.envs import Compose, Transform, TransformedEnv

from ..settings import Settings, get_settings
from ..transforms import KeepKeys, ObservationVector, PathFollowingReward, PathPreview, YawUnitVector
from .env import BASE_KEYS, ETA_ROLL, ETA_Y, WhippleBicycleEnv


def _forward_only(t) -> bool:
    """True when a transform changes nothing on the way in (no inverse keys, no own inverse pass)."""
    if isinstance(t, Compose):
        return all(_forward_only(c) for c in t.transforms)
    return (not t.in_keys_inv and type(t)._inv_call is Transform._inv_call
            and type(t).inv is Transform.inv)


class WhippleTransformedEnv(TransformedEnv):
    """A TransformedEnv that skips TorchRL's inverse pass when no transform has one.

    TorchRL's ``TransformedEnv._step`` clones the input tensordict for the inverse transforms and
    completes the done keys again, about 35 us per step; with forward-only transforms (all of
    ``make_transforms``) and a plain step (no partial-step mask, no preset "next") the result is the
    same without that work, so this class calls the base env and the transforms directly then and
    falls back to TorchRL's path otherwise (e.g. after appending an action transform).
    """

    _forward_sig = None
    _forward_ok = False

    def _step(self, tensordict):
        transforms = self.transform.transforms if isinstance(self.transform, Compose) else [self.transform]
        sig = tuple(map(id, transforms))
        if sig != self._forward_sig:
            self._forward_ok = all(_forward_only(t) for t in transforms)
            self._forward_sig = sig
        if (self._forward_ok and tensordict.get("_step", None) is None
                and tensordict.get("next", None) is None):
            next_tensordict = self.base_env._step(tensordict)
            return self.transform._step(tensordict, next_tensordict)
        return super()._step(tensordict)


def make_transforms(settings: "str | Settings" = "prop", eta_y: float = ETA_Y, eta_roll: float = ETA_ROLL) -> Compose:
    """The transforms of ``settings``: [YawUnitVector], PathPreview, PathFollowingReward, ObservationVector."""
    s = get_settings(settings)
    transforms = []
    if s.yaw_unit_vector:
        transforms.append(YawUnitVector("q", "q_prime"))
    transforms.append(PathPreview(n=4, spacing=s.preview_spacing))
    transforms.append(PathFollowingReward(distance=s.distance, shape=s.reward_shape, chi1=s.chi1,
                                          eta_y=eta_y, eta_roll=eta_roll))
    transforms.append(ObservationVector(["q_prime" if s.yaw_unit_vector else "q", "t_P"], "observation"))
    return Compose(*transforms)


#: The keys a trainer needs (``make_env(..., keys=TRAINING_KEYS)``): the observation, the distance t0
#: of the validation error, the episode-window counters and the failure flag (plus reward and dones).
TRAINING_KEYS = ("observation", "t0", "ride_step", "window_step", "window_end", "window_full",
                 "full_windows", "solver_failed")


def make_env(settings: "str | Settings" = "prop", seed: Optional[int] = None, path=None,
             speed: Optional[float] = None, keys=None, **overrides) -> WhippleTransformedEnv:
    """The Whipple bicycle env with the transforms of ``settings`` ("prop", "alt1" .. "alt5").

    ``keys``: None keeps every key (docs/environment.md); a sequence (e.g. ``TRAINING_KEYS``) keeps
    only those (and reward and the done flags), which makes ParallelEnv and collector copies cheaper.
    ``path``, ``speed`` and ``overrides`` (initial_state, max_episode_steps, ranges, params, config,
    eta_y, eta_roll, n_max, n_min, device) go to ``WhippleBicycleEnv``. ``env.settings`` is the Settings.
    The result's "observation" is the paper's state vector (16 values, 15 for alt1).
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
    env = WhippleTransformedEnv(base, transforms)
    env.settings = s
    return env
