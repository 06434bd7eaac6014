"""The named scenarios of docs/method.md#scenarios-and-metrics (names are part of the interface).

A scenario is a reference trajectory, a wind, a duration, whether sensor noise is on by
default, and whether the run ends in a landing when the wind alarm fires. All start
hovering at rest at p = (0, 0, -2) (paper-line at (0, 0, -1)), yaw 0; the wind force
points along +y (the paper's dominant wind).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from stwind_companion import trajectory
from stwind_companion.registry import Registry
from stwind_companion.trajectory import Trajectory

WIND_DIRECTION_NED = (0.0, 1.0)
"""Unit horizontal direction the scenario wind force points to: +y (east)."""


@dataclass(frozen=True)
class WindSpec:
    """What the scenario's wind is; the runner builds the plant's wind model from it.

    ``kind``: ``force_ramp`` (force of ``magnitude_n`` along WIND_DIRECTION_NED, ramped
    0 -> full over ``ramp_s`` from ``start_s``) or ``air`` (mean air velocity giving
    ``magnitude_n`` of drag force at rest, plus Dryden turbulence).

    The rest are the perturbations a robustness campaign sweeps (the named scenarios
    leave them at their defaults): ``direction_deg``, where the force points, clockwise
    from north (None: WIND_DIRECTION_NED); ``turbulence_scale``, Dryden's W20 as a
    multiple of the mean wind speed (``air``); a gust of peak ``gust_n`` on top of a
    ``force_ramp``, along the same direction, ``one-minus-cosine`` or a ``step`` pulse
    from ``gust_start_s`` lasting ``gust_duration_s``.
    """

    kind: str
    magnitude_n: float
    start_s: float = 0.0
    ramp_s: float = 0.0
    turbulence: bool = False
    direction_deg: float | None = None
    turbulence_scale: float = 1.0
    gust_n: float = 0.0
    gust_shape: str = "one-minus-cosine"
    gust_start_s: float = 0.0
    gust_duration_s: float = 0.0


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    make_trajectory: Callable[[], Trajectory]
    make_wind: Callable[[float], WindSpec]  # from the --wind value (N)
    duration_s: float
    noise_default: bool
    default_wind_n: float
    initial_position_ned: tuple[float, float, float] = (0.0, 0.0, -2.0)
    land_on_alarm: bool = False
    paper: str = "-"


START = (0.0, 0.0, -2.0)

SCENARIOS: Registry[Scenario] = Registry("scenario")
"""The named scenarios (the CLI's ``--scenario`` choices); a new one is registered by its
own name: ``SCENARIOS.register(s.name, s)``."""

for _scenario in (
    Scenario(
        "hover",
        "hold (0,0,-2); force of --wind N along +y ramped in over 2 s from t = 5 s",
        lambda: trajectory.Hover(duration_s=30.0, origin_ned=START),
        lambda w: WindSpec("force_ramp", w, start_s=5.0, ramp_s=2.0),
        30.0,
        noise_default=False,
        default_wind_n=5.0,
    ),
    Scenario(
        "paper-circle",
        "circle R 3 m, period 20 s; force of --wind N along +y ramped 0 -> full over 2 s from t = 5 s",
        lambda: trajectory.Circle(radius_m=3.0, period_s=20.0, duration_s=40.0, origin_ned=START),
        lambda w: WindSpec("force_ramp", w, start_s=5.0, ramp_s=2.0),
        40.0,
        noise_default=False,
        default_wind_n=5.0,
        paper="Fig. 3-4, Table V",
    ),
    Scenario(
        "paper-line",
        "(0,0,-1) -> (0,12,-1) at 0.3 m/s, then hold; 0.2 N mean wind along +y with turbulence; noise on",
        lambda: trajectory.line((0.0, 0.0, 0.0), (0.0, 12.0, 0.0), 0.3, hold_s=5.0, origin_ned=(0.0, 0.0, -1.0)),
        lambda w: WindSpec("air", w, turbulence=True),
        45.0,
        noise_default=True,
        default_wind_n=0.2,
        initial_position_ned=(0.0, 0.0, -1.0),
        paper="Fig. 5-6, Table VI",
    ),
    Scenario(
        "wind-ramp",
        "hold (0,0,-2); force along +y ramping 0 -> 8 N over 40 s; lands on the wind alarm",
        lambda: trajectory.Hover(duration_s=60.0, origin_ned=START),
        lambda w: WindSpec("force_ramp", w, start_s=0.0, ramp_s=40.0),
        60.0,
        noise_default=False,
        default_wind_n=8.0,
        land_on_alarm=True,
        paper="alarm",
    ),
    Scenario(
        "calm",
        "hold (0,0,-2); no wind; sensor noise on; 10 minutes (false alarms)",
        lambda: trajectory.Hover(duration_s=600.0, origin_ned=START),
        lambda w: WindSpec("force_ramp", w),
        600.0,
        noise_default=True,
        default_wind_n=0.0,
        paper="false alarms",
    ),
):
    SCENARIOS.register(_scenario.name, _scenario)


def get_scenario(name: str) -> Scenario:
    """The scenario registered as ``name`` (ValueError naming the known ones)."""
    return SCENARIOS.get(name)
