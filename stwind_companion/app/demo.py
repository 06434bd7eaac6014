"""``stwind-companion demo``: the whole job against the fake ArduCopter, in under a minute.

Starts the fake autopilot (:class:`sitl.server.FakeAutopilot`, the engine of
``stwind-sitl``) on a free local UDP port, with ArduCopter's boot timeline and its
default GUID_OPTIONS 0 (the companion sets bit 3, ``mavlink.set_guid_options``), and
flies the companion against it over MAVLink: ``auto`` engage (GUIDED, arm, NAV_TAKEOFF
to 2 m) -> ``paper-circle`` (R 3 m, period 20 s) with a 5 N wind along +y ramped
in over 2 s at mission t = 5 s -> from t = 40 s the wind ramps on to 8 N (0.25 N/s),
past the 6.5 N alarm -> wind alarm -> LAND -> touchdown, then disarmed or reported
"landed, still armed" (at 8 N the vehicle leans ~38 deg, more than the ~15 deg the land
detector tolerates: docs/arducopter.md#land-and-the-land-detector). A live one-line status, then a summary; logs
(``flight.tlog``, ``cycles.csv``, ``events.csv``, ``summary.json``) and the figure
``flight.png`` go to ``--out``. The exit status is 0 only if the flight went as
described (:func:`check_demo`). Another simulated vehicle (``--vehicle``) flies the
same winds scaled by its LAND capacity (:func:`wind_scale`), so they keep their place
between its capacity-relative warning and alarm levels.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from pathlib import Path

from stwind_companion.simulation.configs import DEFAULT_VEHICLE, check_pair, load_plant

log = logging.getLogger(__name__)

DEMO_MISSION_S = 60.0
"""The circle is flown on past the scenario's 40 s while the wind ramps up to the alarm."""
PAPER_WIND_N = 5.0
RAMP_START_S = 40.0
RAMP_TO_N = 8.0
RAMP_RATE_N_S = 0.25
PAPER_MASS_KG, PAPER_ANGLE_MAX_DEG = 1.05, 45.0
"""The vehicle the demo's winds are given for (config/vehicles/paper-quad.yaml)."""
DEMO_OVERRIDES = {
    "supervisor": {"engage": "auto"},
    "mavlink": {"set_guid_options": True, "streams": {"sim_truth_hz": 10.0}},
    "mission": {"name": "circle", "circle": {"duration_s": DEMO_MISSION_S}},
}
EXPECTED_STATES = ["WAITING_HEALTHY", "ENGAGING", "TAKEOFF", "TRACKING", "LANDING", "DONE"]


class MissionWind:
    """A plant force wind whose profile clock starts when the companion's mission does.

    The fake autopilot's sim clock counts from its boot; the scenario winds of docs/method.md#scenarios-and-metrics are
    timed from the start of the reference. ``start(t0)`` (sim time) is called from the
    supervisor's TRACKING transition; before it the air is calm.
    """

    def __init__(self, profile, drag=None):
        from sitl.plant.wind import ForceWind

        self.inner = ForceWind(profile, drag)
        self.t0: float | None = None

    def start(self, t0_s: float) -> None:
        if self.t0 is None:
            self.t0 = float(t0_s)

    def update(self, t, dt, position_ned, velocity_ned):
        tau = -1e9 if self.t0 is None else t - self.t0
        return self.inner.update(tau, dt, position_ned, velocity_ned)

    def true_force_at(self, mission_time_s: float):
        return self.inner.profile.force_n(mission_time_s)

    @property
    def force_n(self):
        return self.inner.force_n

    @property
    def wind_velocity_ned(self):
        return self.inner.wind_velocity_ned

    @property
    def air_velocity_ned(self):
        return self.inner.air_velocity_ned


def demo_wind_profile(scale: float = 1.0):
    """5 N along +y ramped in over 2 s at t = 5 s, then +3 N at 0.25 N/s from t = 40 s,
    all x ``scale``: the same fractions of LAND's capacity on another vehicle."""
    from sitl.plant.force_profiles import RampForce, SumForce

    extra = (RAMP_TO_N - PAPER_WIND_N) * scale
    return SumForce(
        RampForce((0.0, PAPER_WIND_N * scale, 0.0), 5.0, 2.0),
        RampForce((0.0, extra, 0.0), RAMP_START_S, (RAMP_TO_N - PAPER_WIND_N) / RAMP_RATE_N_S),
    )


def wind_scale(plant) -> float:
    """The simulated vehicle's LAND capacity m g tan(ANGLE_MAX) over the paper vehicle's at
    45 deg (1 for the default preset), so the demo's winds keep their place between the
    capacity-relative warning and alarm levels."""
    own = plant.vehicle.mass_kg * math.tan(math.radians(plant.autopilot.angle_max_deg))
    return own / (PAPER_MASS_KG * math.tan(math.radians(PAPER_ANGLE_MAX_DEG)))


def start_on_tracking(flight, wind: MissionWind) -> None:
    """Start the mission wind's clock at the supervisor's TRACKING transition."""
    sup = flight.supervisor

    def on_state(old, new, why):
        if new.value == "TRACKING":
            wind.start(sup.mission_start_s)

    sup.state_callbacks.append(on_state)


def check_demo(summary: dict, alarm_force_n: float) -> list[str]:
    """What went differently from the description; empty if the demo flew as described."""
    problems = []
    outcome = summary.get("outcome") or {}
    states = [t[2] for t in outcome.get("transitions", [])]
    if states != EXPECTED_STATES:
        problems.append(f"states were {' -> '.join(states)}, expected {' -> '.join(EXPECTED_STATES)}")
    if outcome.get("alarm_time_s") is None:
        problems.append("no wind alarm")
    if outcome.get("land_confirmed_time_s") is None:
        problems.append("LAND never confirmed")
    if outcome.get("touchdown_time_s") is None:
        problems.append("no touchdown detected")
    if not (outcome.get("landed_disarmed") or outcome.get("landed_still_armed")):
        problems.append("neither disarmed nor reported landed-still-armed")
    delay = summary.get("alarm_delay_s")
    if delay is None or not 0.0 < delay <= 3.0:
        problems.append(f"alarm delay after the true force crossed {alarm_force_n:g} N: {delay}")
    return problems


def demo_configs(config_path=None, vehicle: str = DEFAULT_VEHICLE, sitl_config_path=None):
    """(companion config, simulator config) of the demo.

    The paper's vehicle (the default preset, ANGLE_MAX 45 deg so LAND holds the 8 N the
    wind ramps to) flies with the scenario's stale, never-learned MOT_THST_HOVER the
    companion must not trust (``PAPER_VEHICLE_AUTOPILOT``). Another vehicle, or a
    ``sitl_config_path`` given, flies the preset and that file as they are.
    """
    from sitl.autopilot.params import PAPER_VEHICLE_AUTOPILOT
    from stwind_companion.config import load_config

    cfg = load_config(config_path, overrides=DEMO_OVERRIDES)
    stale_hover = vehicle == DEFAULT_VEHICLE and sitl_config_path is None
    plant = load_plant(
        vehicle, sitl_config_path, overrides={"autopilot": PAPER_VEHICLE_AUTOPILOT} if stale_hover else None
    )
    check_pair(cfg, plant)
    return cfg, plant


def run_demo(
    speedup: float | None = None,
    out_dir: str | Path = "stwind-demo",
    config_path=None,
    on_status=None,
    plot: bool = True,
    vehicle: str = DEFAULT_VEHICLE,
    sitl_config_path=None,
) -> tuple[int, dict]:
    """Fly the demo; returns (exit status, summary). Lock-step unless ``speedup`` is given."""
    from sitl.server import FakeAutopilot
    from stwind_companion.app.plot import plot_flight
    from stwind_companion.app.runner import Flight

    cfg, plant = demo_configs(config_path, vehicle, sitl_config_path)
    wind = MissionWind(demo_wind_profile(wind_scale(plant)))
    wall0 = time.monotonic()
    autopilot = FakeAutopilot(plant, links=["udpin:127.0.0.1:0"], lockstep=speedup is None, speedup=speedup, wind=wind)
    flight = None
    try:
        autopilot.start()
        flight = Flight(cfg, url=f"udpout:127.0.0.1:{autopilot.port}", log_dir=out_dir, time_scale=speedup or 1.0)
        flight.connect()
        start_on_tracking(flight, wind)
        flight.run(on_status=on_status)
    finally:
        summary = flight.close() if flight is not None else {}
        autopilot.stop()
    summary["autopilot"] = autopilot.stats()
    summary["wall_time_s"] = time.monotonic() - wall0
    alarm_level = (
        flight.supervisor.alarm.alarm_force_n if flight is not None and flight.supervisor is not None else math.nan
    )
    summary.update(_alarm_delay(flight, wind, alarm_level))
    if plot and flight is not None:
        summary["figure"] = str(plot_flight(flight.folder))
    problems = check_demo(summary, alarm_level)
    summary["problems"] = problems
    if flight is not None:
        flight.flight_log.write_summary(summary)
    return (0 if not problems else 1), summary


def _alarm_delay(flight, wind: MissionWind, alarm_force_n: float) -> dict:
    """Time from the true force crossing the alarm level (profile, mission time) to the alarm."""
    if flight is None or flight.supervisor is None or wind.t0 is None:
        return {}
    alarm_t = flight.supervisor.outcome.alarm_time_s
    crossing = None
    t = 0.0
    while t < DEMO_MISSION_S:
        if math.hypot(*wind.true_force_at(t)[:2]) > alarm_force_n:
            crossing = t
            break
        t += 0.001
    out = {"true_force_crossing_mission_s": crossing}
    if alarm_t is not None and crossing is not None:
        out["alarm_mission_s"] = alarm_t - wind.t0
        out["alarm_delay_s"] = alarm_t - wind.t0 - crossing
    return out


def print_summary(summary: dict, file=sys.stdout) -> None:
    o = summary.get("outcome") or {}
    m = summary.get("metrics") or {}

    def cm(v):
        return f"{v * 100:.1f} cm" if v is not None else "-"

    lines = [
        "",
        f"flight:   {' -> '.join(t[2] for t in o.get('transitions', []))}",
        f"tracking: RMSE {cm(m.get('rmse_m'))}, steady (t > 15 s) {cm(m.get('rmse_steady_m'))}, max {cm(m.get('max_error_m'))}",
        f"wind:     peak estimate {m.get('peak_wind_estimate_n', math.nan):.2f} N, estimate error "
        f"{(m.get('force_relative_error') or math.nan) * 100:.1f} % RMS of the true force (t > 15 s)",
        f"alarm:    at mission t = {summary.get('alarm_mission_s', math.nan):.2f} s, "
        f"{summary.get('alarm_delay_s', math.nan):.2f} s after the true force crossed the alarm level",
        f"landing:  {o.get('reason', '-')}"
        + (f", touchdown at t = {o['touchdown_time_s']:.1f} s" if o.get("touchdown_time_s") else ""),
        f"logs:     {summary.get('log_folder')}  figure: {summary.get('figure', '-')}",
        f"wall:     {summary.get('wall_time_s', math.nan):.1f} s for {summary.get('autopilot', {}).get('sim_time_s', math.nan):.1f} s simulated",
    ]
    if summary.get("problems"):
        lines.append("NOT AS DESCRIBED: " + "; ".join(summary["problems"]))
    print("\n".join(lines), file=file)


def main(args) -> int:
    live = sys.stdout.isatty() and not args.json

    def status(line: str) -> None:
        if live:
            print("\r" + line.ljust(100), end="", flush=True)
        elif not args.json:
            print(line, flush=True)

    code, summary = run_demo(
        speedup=args.speedup,
        out_dir=args.out,
        config_path=args.config,
        on_status=status,
        vehicle=args.vehicle,
        sitl_config_path=args.sitl_config,
    )
    if live:
        print()
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        print_summary(summary)
    return code
