"""The companion flight app: supervisor, missions, wind alarm, logs, plots.

from stwind_companion.app import Flight
flight = Flight(config, url="udpin:0.0.0.0:14550", mission="circle")
flight.connect()            # heartbeat, streams, GUID_OPTIONS, ANGLE_MAX, MOT_THST_HOVER
outcome = flight.run()      # until DONE
summary = flight.close()    # summary.json, logs closed
"""

from stwind_companion.app.mission import Mission, MissionError, load_mission
from stwind_companion.app.runner import Flight, flight_metrics
from stwind_companion.app.supervisor import FlightOutcome, FlightState, Supervisor

__all__ = [
    "Flight",
    "FlightOutcome",
    "FlightState",
    "Mission",
    "MissionError",
    "Supervisor",
    "flight_metrics",
    "load_mission",
]
