"""MAVLink side of the fake ArduCopter: links, telemetry, message handling.

    from sitl.server import FakeAutopilot, free_port
    with FakeAutopilot(links=["udpin:127.0.0.1:0"], lockstep=True) as fa:
        print(fa.port)

See :mod:`sitl.server.server` for how time, lock-step and speed-up work.
"""

from sitl.server.links import FaultSettings, Link, free_port, parse_signing_key
from sitl.server.server import FakeAutopilot

__all__ = ["FakeAutopilot", "FaultSettings", "Link", "free_port", "parse_signing_key"]
