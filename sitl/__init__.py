"""The simulated vehicle (``sitl.plant``) and the fake ArduCopter around it.

``sitl`` has its own configuration (:mod:`sitl.config`, ``sitl/defaults.yaml``). It may use
``stwind_companion.frames``, ``.typedconfig`` (the generic loader) and ``.control`` but
nothing of the companion app (``stwind_companion.app``, ``.config``, ``.mavlink``,
``.simulation``, ``cli``):
dependencies point one way (docs/architecture.md#packages).
"""
