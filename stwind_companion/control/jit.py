"""Optional compilation of numeric kernels with numba (the ``campaign`` extra).

The controller core's per-sample math and the simulator plant's physics are each written
once, as plain functions on floats, tuples and indexable state vectors. A
:class:`Kernels` compiles them (``njit(cache=True)``) and makes state vectors float64
arrays; or it leaves the functions as they are and makes state vectors Python lists,
whose element access is what plain Python is fastest at. Both run the same operations
in the same order: results agree to rounding (libm).

Which one is decided once per process, when the kernels' modules are imported:

- the plant's (``sitl.plant.jit``) compile wherever numba is importable;
- the controller core's (:data:`CONTROL`) only where ``STWIND_COMPILE=1`` is set: the
  campaign's local workers, or a user's own Dask workers started with it. The companion
  that flies a vehicle never imports numba: compiling takes seconds at a kernel's first
  call, which must not happen inside a control loop, and the service's
  MemoryDenyWriteExecute=yes forbids the executable memory numba needs (its import fails).

``NUMBA_DISABLE_JIT=1`` turns both off.

numba's cache (``cache=True``) is keyed by each kernel's own file, not by the files of
the kernels it calls and inlines: a changed law would leave the controller's cycle
cached with the old one. So unless ``NUMBA_CACHE_DIR`` is set, the cache lives in a
directory of its own for each version of the kernels' sources (:func:`cache_directory`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

COMPILE_ENV = "STWIND_COMPILE"
"""Set to 1 to compile the controller core's kernels in a process (see the module docstring)."""


_PACKAGES = Path(__file__).resolve().parents[2]
KERNEL_SOURCES = ("stwind_companion/control", "stwind_companion/frames.py", "sitl/plant")
"""Where every kernel, and everything a kernel calls, is defined (relative to the packages' root)."""


def sources_digest(files: Iterable[Path], root: Path) -> str:
    """A digest of the files' names (relative to ``root``) and contents."""
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cache_directory() -> Path:
    """numba's cache for this version of the kernels' sources (under ``$XDG_CACHE_HOME``)."""
    files = [
        f
        for s in KERNEL_SOURCES
        for f in ((_PACKAGES / s).rglob("*.py") if (_PACKAGES / s).is_dir() else [_PACKAGES / s])
    ]
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "stwind-companion" / "numba" / sources_digest(files, _PACKAGES)


def numba_module():
    """numba, or None where it is not installed or ``NUMBA_DISABLE_JIT=1``; its cache
    directory is :func:`cache_directory` unless ``NUMBA_CACHE_DIR`` names one."""
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return None
    try:
        import numba
    except ImportError:  # the plain install: pure Python
        return None
    if not numba.config.CACHE_DIR:
        numba.config.CACHE_DIR = str(cache_directory())
    return numba


class Kernels:
    """Kernels and state vectors, compiled (``numba``: the module) or plain (None)."""

    def __init__(self, numba) -> None:
        self._numba = numba
        self.compiled = numba is not None

    def kernel(self, function):
        """``numba.njit(cache=True)``, or the function itself."""
        return self._numba.njit(cache=True)(function) if self._numba is not None else function

    def state_vector(self, values):
        """A mutable vector of floats in the form the kernels are fastest on."""
        return np.array(values, dtype=np.float64) if self.compiled else [float(v) for v in values]

    def floats(self, vector, start: int, stop: int) -> tuple:
        """``vector[start:stop]`` as a tuple of Python floats."""
        part = vector[start:stop]
        return tuple(part.tolist()) if self.compiled else tuple(part)

    def table(self, vectors) -> tuple:
        """Vectors as the rows of one table, for a kernel to take as one argument (a
        compiled call costs per argument, an array most): (table, rows). Compiled, the
        table is a 2-D float64 array holding copies of the vectors and ``rows`` are its
        rows as views (the vectors' owners keep these instead, so the table stays their
        state); plain, the table is the list of the vectors themselves and ``rows`` the
        vectors."""
        vectors = list(vectors)
        if not self.compiled:
            return vectors, vectors
        rows = np.zeros((len(vectors), max(len(v) for v in vectors)))
        views = []
        for i, v in enumerate(vectors):
            rows[i, : len(v)] = v
            views.append(rows[i, : len(v)])
        return rows, views


CONTROL = Kernels(numba_module() if os.environ.get(COMPILE_ENV) == "1" else None)
"""The controller core's kernels."""
COMPILED = CONTROL.compiled
kernel, state_vector, table = CONTROL.kernel, CONTROL.state_vector, CONTROL.table
