"""Optional compilation of the plant's kernels with numba (the ``campaign`` extra).

The physics is written once, as plain functions on floats, tuples and indexable state
vectors. With numba installed, :func:`kernel` compiles them (``njit(cache=True)``) and
state vectors are float64 arrays; without it (the drone's Raspberry Pi, a plain
install, or ``NUMBA_DISABLE_JIT=1``) :func:`kernel` is the identity and state vectors
are Python lists, whose element access is what plain Python is fastest at. Both run
the same operations in the same order: results agree to rounding (libm).
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # the plain install: pure Python
    numba = None

COMPILED = numba is not None and not numba.config.DISABLE_JIT
"""Whether :func:`kernel` compiles (numba importable and not disabled)."""


def kernel(function):
    """``numba.njit(cache=True)`` when numba is importable, else the function itself."""
    return numba.njit(cache=True)(function) if numba is not None else function


def state_vector(values):
    """A mutable vector of floats in the form the kernels are fastest on (see the module docstring)."""
    return np.array(values, dtype=np.float64) if COMPILED else [float(v) for v in values]


def floats(vector, start: int, stop: int) -> tuple:
    """``vector[start:stop]`` as a tuple of Python floats."""
    part = vector[start:stop]
    return tuple(part.tolist()) if COMPILED else tuple(part)
