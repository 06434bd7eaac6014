"""6-DOF quadrotor plant (docs/method.md#plant) with the autopilot's inner loop.

One job per module: :mod:`.rigid_body` (dynamics, ground), :mod:`.motors` (rotors,
mixer, ESC curve), :mod:`.force_profiles` (the wind as a force of time), :mod:`.wind`
(the plant's wind models, Dryden, drag), :mod:`.sensors` (the
EKF-like estimate), :mod:`.inner_loop` (attitude controllers), and the facade
:class:`SimulatedQuadrotor` in :mod:`.quadrotor`.
"""

from sitl.plant.force_profiles import (
    AdjustableForce,
    ConstantForce,
    OneMinusCosineGust,
    RampForce,
    SinusoidForce,
    StepForce,
    SumForce,
)
from sitl.plant.quadrotor import SimulatedQuadrotor, TruthState
from sitl.plant.sensors import EstimatedState
from sitl.plant.wind import AirVelocityWind, DragModel, DrydenTurbulence, ForceWind, WindModel, make_dryden

__all__ = [
    "AdjustableForce",
    "AirVelocityWind",
    "ConstantForce",
    "DragModel",
    "DrydenTurbulence",
    "EstimatedState",
    "ForceWind",
    "OneMinusCosineGust",
    "RampForce",
    "SimulatedQuadrotor",
    "SinusoidForce",
    "StepForce",
    "SumForce",
    "TruthState",
    "WindModel",
    "make_dryden",
]
