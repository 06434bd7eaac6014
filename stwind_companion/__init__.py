"""stwind-companion: observer-based super-twisting outer loop for ArduCopter.

Layout (dependencies point one way):

- ``stwind_companion.frames``  : the one module of frame/unit conversions (pure math).
- ``stwind_companion.typedconfig`` : the generic YAML -> dataclass loader (no schema).
- ``stwind_companion.config``  : the companion's typed, validated configuration (pure data).
- ``stwind_companion.control`` : the controller core; pure, synchronous, no MAVLink.
- ``stwind_companion.mavlink`` : thin MAVLink layer (connection, decoding, encoding).
- ``stwind_companion.app``     : supervisor, wind alarm, missions; composes the above.
- ``sitl``                     : the simulated vehicle and fake autopilot, with its own
  config (``sitl.config``); it may use ``frames``, ``typedconfig`` and ``control`` but
  nothing of the app.
"""

__version__ = "0.1.0"
