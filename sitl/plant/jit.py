"""The plant's kernels: compiled with numba wherever it is importable (the ``campaign``
extra), else plain Python; see :mod:`stwind_companion.control.jit`, whose
:class:`~stwind_companion.control.jit.Kernels` these are. ``NUMBA_DISABLE_JIT=1`` runs
them in plain Python."""

from stwind_companion.control.jit import Kernels, numba_module

PLANT = Kernels(numba_module())
COMPILED = PLANT.compiled
"""Whether :func:`kernel` compiles (numba importable and not disabled)."""
kernel, state_vector, floats = PLANT.kernel, PLANT.state_vector, PLANT.floats
