"""The Whipple benchmark bicycle simulated in Exudyn (physics only: no torch, no paths).

See docs/bicycle.md for frames, minimal coordinates, the mappings and the steering drive.
"""
from .parameters import STEER_SET_LIMIT, BicycleParameters, SimulationConfig, SteeringDrive
from .kinematics import MINIMAL_COORDINATES, minimal_state
from .simulation import BicycleSimulation, StepResult


def linearized_eigenvalues(speed, *args, **kwargs):
    """Lateral eigenvalues (1/s) of the uncontrolled Exudyn model; see :mod:`.linear`."""
    from .linear import linearized_eigenvalues as _impl

    return _impl(speed, *args, **kwargs)


__all__ = ["BicycleParameters", "SteeringDrive", "SimulationConfig", "BicycleSimulation",
           "StepResult", "minimal_state", "linearized_eigenvalues", "STEER_SET_LIMIT",
           "MINIMAL_COORDINATES"]
