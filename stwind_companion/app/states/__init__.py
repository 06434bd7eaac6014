"""The supervisor's flight states, one class each (ArduCopter/mode.h and its mode_*.cpp).

``base.py`` is the contract and life cycle (:class:`SupervisorState`); the
:class:`~stwind_companion.app.supervisor.Supervisor` is their context.
"""

from stwind_companion.app.states.base import (
    FLYING_STATES,
    NO_CYCLE,
    Connecting,
    Cycle,
    Done,
    FlightOutcome,
    FlightState,
    SupervisorState,
)
from stwind_companion.app.states.flight import Takeoff, Tracking
from stwind_companion.app.states.landing import Landing, Touchdown
from stwind_companion.app.states.link_lost import LinkLost, link_back
from stwind_companion.app.states.startup import Engaging, WaitingHealthy
from stwind_companion.app.states.yielded import Yielded

__all__ = [
    "FLYING_STATES",
    "NO_CYCLE",
    "Connecting",
    "Cycle",
    "Done",
    "Engaging",
    "FlightOutcome",
    "FlightState",
    "Landing",
    "LinkLost",
    "SupervisorState",
    "Takeoff",
    "Touchdown",
    "Tracking",
    "WaitingHealthy",
    "Yielded",
    "link_back",
]
