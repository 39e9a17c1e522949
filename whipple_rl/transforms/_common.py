"""Helpers shared by the transforms: specs of the parent's batch shape, the base env that holds the path."""
from __future__ import annotations

from typing import Any

import torch
from torchrl.data import Unbounded
from torchrl.envs import TransformedEnv

FLOAT = torch.float32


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
    while isinstance(env, TransformedEnv):
        env = env.base_env
    if not hasattr(env, "path"):
        raise RuntimeError(f"{type(transform).__name__}: base env {type(env).__name__} has no `path`")
    return env
