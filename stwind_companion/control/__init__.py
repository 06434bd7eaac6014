"""The controller core: pure, synchronous, no MAVLink, no simulator (the public API).

from stwind_companion.control import make_controller, VehicleState, Reference
ctl = make_controller("sta-observer", config)
cmd = ctl.update(state, ref, dt)       # AttitudeThrustCommand (rad, N)
ctl.wind_force_estimate_n              # (Fx, Fy) N, NED
"""

from stwind_companion.control.controllers import (
    CONTROLLERS,
    ControllerRecipe,
    OuterLoopController,
    make_controller,
    tilt_limited_attitude,
)
from stwind_companion.control.laws import Law
from stwind_companion.control.observer import (
    SuperTwistingDifferentiator,
    WindEstimate,
    WindObserver,
    thrust_acceleration_xy,
)
from stwind_companion.control.thrust import ThrustMapping, ThrustScaleEstimator
from stwind_companion.control.types import AttitudeThrustCommand, Reference, VehicleState

__all__ = [
    "CONTROLLERS",
    "AttitudeThrustCommand",
    "ControllerRecipe",
    "Law",
    "OuterLoopController",
    "Reference",
    "SuperTwistingDifferentiator",
    "ThrustMapping",
    "ThrustScaleEstimator",
    "VehicleState",
    "WindEstimate",
    "WindObserver",
    "make_controller",
    "thrust_acceleration_xy",
    "tilt_limited_attitude",
]
