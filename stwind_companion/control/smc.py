"""Sliding-mode building blocks shared by every law and observer (kernels: see
:mod:`stwind_companion.control.jit`)."""

from __future__ import annotations

import math

from stwind_companion.control.jit import kernel


@kernel
def sign(x: float) -> float:
    """sgn with sgn(0) = 0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@kernel
def sat(x: float) -> float:
    """Unit saturation (paper eq. 54)."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


@kernel
def switch(x: float, eps: float) -> float:
    """sgn(x), or sat(x/eps) where a boundary layer eps > 0 is configured."""
    return sat(x / eps) if eps > 0.0 else sign(x)


@kernel
def signed_power(x: float, p: float) -> float:
    """|x|^p sgn(x) (never ``x**p``, which is complex for x < 0)."""
    return math.copysign(abs(x) ** p, x) if x != 0.0 else 0.0
