"""Vehicle side of the fake ArduCopter, with no I/O.

:class:`~sitl.autopilot.firmware.Firmware` runs the main loop around the ``sitl.plant``
quadrotor: the flight modes (one class each in :mod:`sitl.autopilot.modes`), arming
(:mod:`~sitl.autopilot.arming`), the land detector (:mod:`~sitl.autopilot.land_detector`),
the EKF failsafe (:mod:`~sitl.autopilot.failsafe`) and the EKF timeline;
:mod:`sitl.server` puts MAVLink around it.
"""

from sitl.autopilot.firmware import Firmware, FlownTarget
from sitl.autopilot.modes import Mode
from sitl.autopilot.params import AutopilotParameters
from sitl.autopilot.sim_wind import ParameterWind

__all__ = ["AutopilotParameters", "Firmware", "FlownTarget", "Mode", "ParameterWind"]
