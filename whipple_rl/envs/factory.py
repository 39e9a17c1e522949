"""``make_env``: the fully transformed env for one of the paper's settings."""
from __future__ import annotations

from typing import Optional

from tensordict import TensorDict, is_tensor_collection
import torch
from torchrl.envs import Compose, Transform, TransformedEnv
from torchrl.envs.utils import _StepMDP

from ..settings import Settings, get_settings
from ..transforms import KeepKeys, ObservationVector, PathFollowingReward, PathPreview, YawUnitVector
from ..transforms.relative import PathRelativeState
from .env import BASE_KEYS, ETA_ROLL, ETA_Y, WhippleBicycleEnv


def _forward_only(t) -> bool:
    """True when a transform changes nothing on the way in (no inverse keys, no own inverse pass) and
    has no post-step-MDP hook."""
    if isinstance(t, Compose):
        return all(_forward_only(c) for c in t.transforms)
    return (not t.in_keys_inv and type(t)._inv_call is Transform._inv_call
            and type(t).inv is Transform.inv
            and type(t)._post_step_mdp_hooks is Transform._post_step_mdp_hooks)


class _FastStepMDP:
    """TorchRL's ``step_mdp`` as the env's ``_step_mdp`` (keep the root's other entries and the action,
    drop "next", reward, done keys and "_reset", take the observation and done keys from "next"),
    for a flat key layout and a root without nested tensordicts; anything else goes to ``fallback``
    (TorchRL's ``_StepMDP``). Same entries (in another order), same tensors (no copies), about 40 us
    less per step."""

    def __init__(self, env, fallback):
        self.fallback = fallback
        keys_next = list(env._observation_keys_step_mdp) + list(env._done_keys_step_mdp)
        excluded = (["next", "_reset"] + list(env._done_keys_step_mdp)
                    + [k for k in env._reward_keys_step_mdp if k not in env._state_keys_step_mdp])
        self.flat = all(isinstance(k, str) for k in keys_next + excluded + list(env._state_keys_step_mdp))
        self.keys_next = tuple(keys_next)
        self.keys_next_set = frozenset(keys_next)
        self.excluded = frozenset(excluded)

    def __call__(self, tensordict):
        if not self.flat or type(tensordict) is not TensorDict:
            return self.fallback(tensordict)
        nxt = tensordict._tensordict.get("next")
        if type(nxt) is not TensorDict:
            return self.fallback(tensordict)
        root, nd = tensordict._tensordict, nxt._tensordict
        from_next = self.keys_next_set
        # dict and set operations in C: the observation and done entries of "next" ...
        source = dict(nd)
        for key in nd.keys() - from_next:          # e.g. the reward
            del source[key]
        for key in (root.keys() & from_next) - nd.keys():   # absent from "next": the root's value stays
            source[key] = root[key]
        # ... and the root's other entries (the action, policy outputs), not copied
        for key in root.keys() - from_next - self.excluded:
            value = root[key]
            if type(value) is not torch.Tensor and is_tensor_collection(value):
                return self.fallback(tensordict)   # nested data: let TorchRL copy it as it does
            source[key] = value
        return TensorDict._new_unsafe(source=source, batch_size=tensordict.batch_size, device=tensordict.device,
                                      nested=False)  # values are tensors (nested data fell back above)


class WhippleTransformedEnv(TransformedEnv):
    """A TransformedEnv with a short path through TorchRL's per-step machinery.

    With forward-only transforms (all of ``make_transforms``) and a plain step (batch size [], no
    partial-step mask, no preset "next", type checks off) this class

    - skips TorchRL's inverse pass in ``_step`` (``TransformedEnv._step`` clones the input for the
      inverse transforms and completes the done keys again: about 35 us per step),
    - skips ``step``'s shape, reward and done-key completion pass when the step output already has
      every done key and a reward of the spec's shape,
    - uses ``_FastStepMDP`` for ``step_mdp`` (``step_and_maybe_reset``, ``rollout``),
    - runs ``step_and_maybe_reset`` as step, step_mdp, maybe_reset without the generic checks
      (compiled variant, post-step-MDP hooks (none: checked per transform), native auto-reset,
      device move: none of them apply),

    and falls back to TorchRL's code otherwise (e.g. after appending an action transform). The result
    is the same tensordicts (tests/test_env_fast_path.py compares rollouts with resets entry by entry).
    """

    def _plain_parts(self):
        """(base_env, transform, _call methods or None) when every transform is forward-only and the env unbatched, else None.

        Cached on the identities of the base env, the transform and its members (an appended or
        replaced transform is seen at the next step); about 2 us per call instead of ~10 for the
        properties it replaces."""
        mods = self.__dict__["_modules"]
        transform, base = mods.get("_transform"), mods.get("base_env")
        if type(transform) is Compose:   # its ModuleList's members, without nn.Module attribute lookups
            transforms = tuple(transform.__dict__["_modules"]["transforms"].__dict__["_modules"].values())
        elif isinstance(transform, Compose):
            transforms = tuple(transform.transforms)
        else:
            transforms = (transform,)
        sig = (id(transform), id(base), *map(id, transforms))
        cache = self.__dict__.get("_plain_cache")
        if cache is None or cache[0] != sig:
            parts = None
            if (base is not None and transform is not None and all(_forward_only(t) for t in transforms)
                    and base._post_step_mdp_hooks is None and not self.batch_size):
                # members that keep Transform._step (it only calls _call) are called as _call directly
                calls = ([t._call for t in transforms] if all(type(t)._step is Transform._step for t in transforms)
                         else None)
                parts = (base, transform, calls)
            cache = self.__dict__["_plain_cache"] = (sig, parts)
        return cache[1]

    @staticmethod
    def _forward(tensordict, parts):
        """The base env's step and the forward transforms (``parts`` from ``_plain_parts``)."""
        base, transform, calls = parts
        nxt = base._step(tensordict)
        if calls is None:
            return transform._step(tensordict, nxt)
        for call in calls:   # Compose._step -> Transform._step -> _call, without the two layers of calls
            nxt = call(nxt)
        return nxt

    def _step(self, tensordict):
        parts = self._plain_parts()
        if parts is not None and tensordict.get("_step", None) is None and tensordict.get("next", None) is None:
            return self._forward(tensordict, parts)
        return super()._step(tensordict)

    def step(self, tensordict):
        return self._plain_step(tensordict, self._plain_parts())

    def _plain_step(self, tensordict, parts):
        if parts is None or tensordict.batch_dims or parts[0].run_type_checks:
            return super().step(tensordict)
        keys = tensordict._tensordict if type(tensordict) is TensorDict else tensordict.keys()
        if "_step" in keys or "next" in keys:
            return super().step(tensordict)
        nxt = self._forward(tensordict, parts)
        done_keys, reward_shapes = self._cached("_whipple_step_spec", lambda: (
            frozenset(self.done_keys), {k: self.output_spec["full_reward_spec"][k].shape for k in self.reward_keys}))
        entries = nxt._tensordict if type(nxt) is TensorDict else dict(nxt.items())
        complete = done_keys <= entries.keys() and all(
            k in entries and entries[k].shape == shape for k, shape in reward_shapes.items())
        if not complete:
            nxt = self._step_proc_data(nxt)
        tensordict._set_str("next", nxt, validated=True, inplace=False, non_blocking=False)
        return tensordict

    def step_and_maybe_reset(self, tensordict):
        # TorchRL's EnvBase._step_and_maybe_reset without its generic checks, for the plain case
        parts = self._plain_parts()
        if (parts is None or self.__dict__.get("_compiled_step_and_maybe_reset") is not None
                or self.__dict__.get("_torchrl_native_autoreset", False)
                or tensordict.device != self._cached("_whipple_device", lambda: (self.device,))[0]):
            return super().step_and_maybe_reset(tensordict)
        tensordict = self._plain_step(tensordict, parts)
        root = self._step_mdp(tensordict)
        done = root._tensordict.get("done") if type(root) is TensorDict else None
        if (done is not None and done.shape == (1,) and not done.item()
                and self._cached("_whipple_simple_done", lambda: (self._simple_done,))[0]):
            return tensordict, root   # not done: maybe_reset would return it unchanged
        return tensordict, self.maybe_reset(root)

    def _cached(self, name, make):
        """``make()`` cached in the env's ``_cache`` like TorchRL's own per-spec values (cleared
        whenever TorchRL clears its cache, not cached while the specs are unlocked)."""
        cache = self.__dict__.get("_cache")
        value = None if cache is None else cache.get(name)
        if value is None:
            value = make()
            if self.is_spec_locked and self.__dict__.get("cache_specs", True):
                self.__dict__.setdefault("_cache", {})[name] = value
        return value

    @property
    def _step_mdp(self):
        return self._cached("_whipple_step_mdp", lambda: _FastStepMDP(self, _StepMDP(self, exclude_action=False)))


def make_transforms(settings: "str | Settings" = "prop", eta_y: float = ETA_Y, eta_roll: float = ETA_ROLL) -> Compose:
    """The transforms of ``settings``: [YawUnitVector], PathPreview, PathFollowingReward, ObservationVector;
    for the path-relative observation (``rel``) PathRelativeState ("q_rel") instead of YawUnitVector."""
    s = get_settings(settings)
    relative = s.observation == "relative"
    transforms = []
    if s.yaw_unit_vector and not relative:
        transforms.append(YawUnitVector("q", "q_prime"))
    transforms.append(PathPreview(n=4, spacing=s.preview_spacing))
    if relative:
        transforms.append(PathRelativeState("q_rel"))
    transforms.append(PathFollowingReward(distance=s.distance, shape=s.reward_shape, chi1=s.chi1,
                                          eta_y=eta_y, eta_roll=eta_roll))
    state = "q_rel" if relative else "q_prime" if s.yaw_unit_vector else "q"
    transforms.append(ObservationVector([state, "t_P"], "observation"))
    return Compose(*transforms)


#: The keys a trainer needs (``make_env(..., keys=TRAINING_KEYS)``): the observation, the distance t0
#: of the validation error, the episode-window counters and the failure flag (plus reward and dones).
TRAINING_KEYS = ("observation", "t0", "ride_step", "window_step", "window_end", "window_full",
                 "full_windows", "solver_failed")


def make_env(settings: "str | Settings" = "prop", seed: Optional[int] = None, path=None,
             speed: Optional[float] = None, keys=None, **overrides) -> WhippleTransformedEnv:
    """The Whipple bicycle env with the transforms of ``settings`` ("prop", "alt1" .. "alt5", "rel").

    ``keys``: None keeps every key (docs/environment.md); a sequence (e.g. ``TRAINING_KEYS``) keeps
    only those (and reward and the done flags), which makes ParallelEnv and collector copies cheaper.
    ``path``, ``speed`` and ``overrides`` (initial_state, max_episode_steps, ranges, params, config,
    eta_y, eta_roll, n_max, n_min, device) go to ``WhippleBicycleEnv``. ``env.settings`` is the Settings.
    The result's "observation" is the paper's state vector (16 values, 15 for alt1), or for "rel" the
    path-relative state (12 values, ``whipple_rl.settings.feature_names``).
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
