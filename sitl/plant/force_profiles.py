"""Wind force profiles: the paper's wind given directly as a force of time (docs/method.md#plant).

Tiny objects with ``force_n(t) -> (fx, fy, fz)`` in N, NED, the direction being where the
force pushes: :class:`ConstantForce`, :class:`StepForce`, :class:`RampForce`,
:class:`OneMinusCosineGust`, :class:`SinusoidForce`, :class:`AdjustableForce` (set live)
and :class:`SumForce`. :class:`~sitl.plant.wind.ForceWind` makes one the plant's wind.

A profile fixed for the whole flight (every one but :class:`AdjustableForce`) also has
``forces_n(times) -> array (n, 3)``: the same values as ``force_n`` at each time, bit for
bit (the same operations in the same order; the trigonometry through :mod:`math`), so
the plant can take a second of forces in one call instead of one call per physics step
(:func:`fixed_for_the_flight` tells which).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

Vec3 = tuple[float, float, float]
ZERO: Vec3 = (0.0, 0.0, 0.0)


def vec3(v, name: str) -> Vec3:
    out = tuple(float(c) for c in v)
    if len(out) != 3 or not all(math.isfinite(c) for c in out):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
    return out  # type: ignore[return-value]


def _scaled(v: Vec3, k: float) -> Vec3:
    return (v[0] * k, v[1] * k, v[2] * k)


def _rows(times: np.ndarray, where: np.ndarray, vector: Vec3, scale=None) -> np.ndarray:
    """(len(times), 3): ``vector`` (times ``scale``, one factor per selected time) at the
    times selected by ``where``, zero elsewhere."""
    out = np.zeros((len(times), 3))
    out[where] = vector if scale is None else np.outer(scale, vector)
    return out


def _math_map(function, values: np.ndarray) -> np.ndarray:
    """``function`` (one of :mod:`math`'s) of each value: numpy's own sin and cos may round
    differently, and the vectorised profiles must equal ``force_n`` exactly."""
    return np.array([function(v) for v in values.tolist()], dtype=float)


class ForceProfile(Protocol):
    def force_n(self, t: float) -> Vec3: ...


class ConstantForce:
    """F(t) = F."""

    __slots__ = ("force",)

    def __init__(self, force_ned):
        self.force = vec3(force_ned, "force")

    def force_n(self, t: float) -> Vec3:
        return self.force

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        return np.tile(self.force, (len(times), 1))


class StepForce:
    """F(t) = 0 before ``start_s``, F from then on."""

    __slots__ = ("force", "start_s")

    def __init__(self, force_ned, start_s: float):
        self.force = vec3(force_ned, "force")
        self.start_s = float(start_s)

    def force_n(self, t: float) -> Vec3:
        return self.force if t >= self.start_s else ZERO

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        return _rows(times, times >= self.start_s, self.force)


class RampForce:
    """0 before ``start_s``, rising linearly to F over ``duration_s``, then F (0 s: a step)."""

    __slots__ = ("force", "start_s", "duration_s")

    def __init__(self, force_ned, start_s: float, duration_s: float):
        if not duration_s >= 0.0:
            raise ValueError(f"ramp duration must be >= 0 s, got {duration_s}")
        self.force = vec3(force_ned, "force")
        self.start_s = float(start_s)
        self.duration_s = float(duration_s)

    def force_n(self, t: float) -> Vec3:
        if t < self.start_s:
            return ZERO
        if t >= self.start_s + self.duration_s:
            return self.force
        return _scaled(self.force, (t - self.start_s) / self.duration_s)

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        after = times >= self.start_s + self.duration_s
        out = _rows(times, after, self.force)
        rising = (times >= self.start_s) & ~after
        if rising.any():
            out[rising] = np.outer((times[rising] - self.start_s) / self.duration_s, self.force)
        return out


class OneMinusCosineGust:
    """The full "1-cosine" pulse: F(t) = F/2 (1 - cos(2 pi (t - t0) / T)) on [t0, t0 + T], else 0.

    It rises smoothly to the peak F at t0 + T/2 and returns to zero at t0 + T (the gust
    form of load studies; the MIL-F-8785C ramp-and-hold form "ramps up to V_m and stays",
    control_anchors 6, is not this class).
    """

    __slots__ = ("peak", "start_s", "duration_s")

    def __init__(self, peak_force_ned, start_s: float, duration_s: float):
        if not duration_s > 0.0:
            raise ValueError(f"gust duration must be > 0 s, got {duration_s}")
        self.peak = vec3(peak_force_ned, "peak force")
        self.start_s = float(start_s)
        self.duration_s = float(duration_s)

    def force_n(self, t: float) -> Vec3:
        x = (t - self.start_s) / self.duration_s
        if x <= 0.0 or x >= 1.0:
            return ZERO
        return _scaled(self.peak, 0.5 * (1.0 - math.cos(2.0 * math.pi * x)))

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        x = (times - self.start_s) / self.duration_s
        inside = (x > 0.0) & (x < 1.0)
        return _rows(times, inside, self.peak, 0.5 * (1.0 - _math_map(math.cos, 2.0 * math.pi * x[inside])))


class SinusoidForce:
    """F(t) = offset + amplitude sin(2 pi f t + phase), per NED axis."""

    __slots__ = ("amplitude", "frequency_hz", "phase_rad", "offset")

    def __init__(self, amplitude_ned, frequency_hz: float, phase_rad: float = 0.0, offset_ned=ZERO):
        self.amplitude = vec3(amplitude_ned, "amplitude")
        self.offset = vec3(offset_ned, "offset")
        self.frequency_hz = float(frequency_hz)
        self.phase_rad = float(phase_rad)

    def force_n(self, t: float) -> Vec3:
        s = math.sin(2.0 * math.pi * self.frequency_hz * t + self.phase_rad)
        a, o = self.amplitude, self.offset
        return (o[0] + a[0] * s, o[1] + a[1] * s, o[2] + a[2] * s)

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        s = _math_map(math.sin, 2.0 * math.pi * self.frequency_hz * times + self.phase_rad)
        return np.array(self.offset) + np.outer(s, self.amplitude)


class SumForce:
    """The sum of several profiles."""

    __slots__ = ("parts",)

    def __init__(self, *parts: ForceProfile):
        self.parts = tuple(parts)

    def force_n(self, t: float) -> Vec3:
        fx = fy = fz = 0.0
        for part in self.parts:
            x, y, z = part.force_n(t)
            fx, fy, fz = fx + x, fy + y, fz + z
        return (fx, fy, fz)

    def forces_n(self, times: np.ndarray) -> np.ndarray:
        out = np.zeros((len(times), 3))
        for part in self.parts:
            out = out + part.forces_n(times)
        return out


def fixed_for_the_flight(profile: ForceProfile) -> bool:
    """Whether ``profile`` can be evaluated ahead (``forces_n``): not set live, nor a sum with such a part."""
    if isinstance(profile, SumForce):
        return all(fixed_for_the_flight(part) for part in profile.parts)
    return hasattr(profile, "forces_n")


class AdjustableForce:
    """A force set live (e.g. by a parameter), reached through a linear ramp of ``ramp_s``."""

    __slots__ = ("_from", "_to", "_t0", "_ramp_s")

    def __init__(self, force_ned=ZERO):
        self._from = self._to = vec3(force_ned, "force")
        self._t0 = 0.0
        self._ramp_s = 0.0

    def set(self, force_ned, t: float, ramp_s: float = 0.0) -> None:
        """From time ``t`` move from the force acting then to ``force_ned`` over ``ramp_s``."""
        self._from = self.force_n(t)
        self._to = vec3(force_ned, "force")
        self._t0 = float(t)
        self._ramp_s = max(0.0, float(ramp_s))

    def force_n(self, t: float) -> Vec3:
        x = 1.0 if self._ramp_s == 0.0 else (t - self._t0) / self._ramp_s
        if x >= 1.0:
            return self._to
        x = max(x, 0.0)
        a, b = self._from, self._to
        return (a[0] + (b[0] - a[0]) * x, a[1] + (b[1] - a[1]) * x, a[2] + (b[2] - a[2]) * x)
