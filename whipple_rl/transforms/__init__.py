"""TorchRL transforms with the paper's options: q', preview, reward, observation vector.

Each reads the keys the base env (``whipple_rl.envs.WhippleBicycleEnv``) writes; ``PathPreview``
also reads the env's path (``find_base_env(self).path``). Compose your own the same way
(docs/custom-transforms.md).
"""
from ._common import find_base_env
from .noise import SensorNoise
from .observation import ObservationVector
from .preview import PathPreview, preview_spacing
from .select import KeepKeys
from .reward import ETA_ROLL, ETA_ROLL_RATE, ETA_Y, PathFollowingReward, rho_roll, rho_y
from .relative import PathRelativeState
from .termination import PathTermination
from .yaw import YawUnitVector

__all__ = ["YawUnitVector", "PathPreview", "PathRelativeState", "PathFollowingReward", "ObservationVector",
           "PathTermination", "KeepKeys", "SensorNoise",
           "find_base_env", "preview_spacing", "rho_y", "rho_roll", "ETA_Y", "ETA_ROLL", "ETA_ROLL_RATE"]
