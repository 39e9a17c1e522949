"""Helpers shared by the transforms: finding the base environment that holds the path."""
from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict
from tensordict.base import NO_DEFAULT
from torchrl.data import Unbounded

FLOAT = torch.float32


def get_entry(td, key: str):
    """``td.get(key)`` (KeyError when absent), without tensordict's key checks for a plain
    TensorDict and a string key."""
    if type(td) is TensorDict and type(key) is str:
        return td._get_str(key, NO_DEFAULT)
    return td.get(key)


def set_entry(td, key: str, value: torch.Tensor):
    """``td.set(key, value)``; for one env's step output (a plain TensorDict with batch size [])
    without tensordict's per-call validation (the transforms build values of their spec's shape),
    which is a measurable part of a step (docs/environment.md, performance)."""
    if type(td) is TensorDict and not td.batch_dims and type(value) is torch.Tensor:
        td._set_str(key, value, validated=True, inplace=False, non_blocking=False)
        return td
    return td.set(key, value)


def unbounded(n: int, dtype: torch.dtype = FLOAT, like=None) -> Unbounded:
    """An Unbounded spec of shape (*batch, n): the batch dims and device of ``like`` (a spec) when
    given, so that the transforms also declare correct specs on batched parents."""
    device = getattr(like, "device", None)
    batch = tuple(like.shape[:-1]) if like is not None else ()
    return Unbounded(shape=(*batch, n), dtype=dtype, device=device)


def find_base_env(transform) -> Any:
    """The innermost (untransformed) env that contains ``transform``.

    Transforms that need the path (a python object kept on the base env, not in the tensordict)
    read it from here: ``find_base_env(self).path``. Raises RuntimeError when the transform is not
    attached to an env (e.g. applied to replay-buffer data, where no path is known).
    """
    try:
        env = transform.container
    except AttributeError:
        env = None
    if env is None:
        raise RuntimeError(f"{type(transform).__name__} needs the path of its environment; attach it "
                           "to a TransformedEnv whose base env has a `path` attribute")
    while hasattr(env, "base_env"):
        env = env.base_env
    if not hasattr(env, "path"):
        raise RuntimeError(f"{type(transform).__name__}: base env {type(env).__name__} has no `path`")
    return env
