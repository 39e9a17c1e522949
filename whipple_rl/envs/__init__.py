"""TorchRL environment of the Whipple bicycle on a path (and a Gymnasium adapter).

``make_env(settings)`` gives the transformed env of one of the paper's settings; ``WhippleBicycleEnv``
is the base env; ``ResetRanges`` the reset/curriculum ranges. See docs/environment.md.
"""
from .env import BASE_KEYS, ETA_ROLL, ETA_Y, N_MAX, N_MIN, STEER_LIMIT, WhippleBicycleEnv
from .factory import TRAINING_KEYS, make_env, make_transforms
from .parallel import make_parallel_env
from .ranges import SPEED_PARTS, ResetRanges

__all__ = ["WhippleBicycleEnv", "BASE_KEYS", "ResetRanges", "make_env", "make_transforms", "TRAINING_KEYS",
           "make_parallel_env", "ETA_Y", "ETA_ROLL",
           "N_MAX", "N_MIN", "STEER_LIMIT", "SPEED_PARTS"]

try:  # register "WhippleBicycle-v0" with Gymnasium on import
    from .gym_adapter import register_envs

    register_envs()
except ImportError:  # pragma: no cover - gymnasium missing
    pass
