"""The autopilot's parameters in ``stwind-companion check``: GUID_OPTIONS, GUID_TIMEOUT,
the companion watchdog script, the vehicle profile against the motor parameters, ANGLE_MAX
against the wind alarm."""

from __future__ import annotations

import math
from pathlib import Path

from stwind_companion.alarm import WindAlarm
from stwind_companion.app.runner import DEFAULT_HOVER_THROTTLE
from stwind_companion.app.supervisor import CAPACITY_MARGIN
from stwind_companion.config import THRUST_TO_WEIGHT_RANGE
from stwind_companion.copter_modes import mode_name
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.mavlink import CommandFailed, EngageRefused
from stwind_companion.mavlink.vehicle import land_capacity_n
from stwind_companion.service.check_report import FAIL, INFO, PASS, CheckReport, split_fix

MIN_THRUST_TO_WEIGHT = THRUST_TO_WEIGHT_RANGE[0]


def guid_options(report: CheckReport, config, vehicle) -> None:
    try:
        value = vehicle.check_guid_options(set_if_missing=False)
    except EngageRefused as exc:
        if config.mavlink.set_guid_options:
            report.add("GUID_OPTIONS", PASS, "bit 3 (8) missing; `run` sets it on connect (mavlink.set_guid_options)")
        else:
            report.add("GUID_OPTIONS", FAIL, *split_fix(str(exc)))
        return
    except CommandFailed as exc:
        report.add("GUID_OPTIONS", FAIL, f"not readable: {exc}", "Copter 4.1 or newer is needed (GUID_OPTIONS bit 3)")
        return
    report.add("GUID_OPTIONS", PASS, f"{value}: bit 3 (8) set, SET_ATTITUDE_TARGET.thrust is thrust")


RECOMMENDED_GUID_TIMEOUT_S = 0.5
"""GUID_TIMEOUT the deploy guide sets: how long ArduCopter flies the last
SET_ATTITUDE_TARGET after the link goes quiet before it levels (docs/arducopter.md#guided-timeout)."""


def hold_drift_m(config, seconds: float) -> float:
    """Worst drift from holding one command for ``seconds``: a target at the companion's
    tilt limit accelerates the vehicle at g tan(angle_max), 1/2 a t^2 off its path."""
    return 0.5 * GRAVITY_M_S2 * math.tan(config.limits.angle_max_rad) * seconds**2


def guid_timeout(report: CheckReport, config, vehicle) -> None:
    value = vehicle.try_read_param("GUID_TIMEOUT")
    if value is None:
        report.add("GUID_TIMEOUT", FAIL, "not readable", "Copter 4.1 or newer is needed")
        return
    held = max(value, 0.1)  # ModeGuided::get_timeout_ms(): at least 0.1 s
    text = (
        f"{value:g} s: after a link loss the vehicle flies the last target {held:g} s, then levels and holds "
        f"altitude (drift while held: up to {hold_drift_m(config, held):.1f} m at the {config.limits.angle_max_deg:g} "
        f"deg tilt limit); the companion resumes bumplessly within link.resume_s {config.link.resume_s:g} s, "
        "else lands"
    )
    if held > RECOMMENDED_GUID_TIMEOUT_S * 2.0:
        text += (
            f"; recommended {RECOMMENDED_GUID_TIMEOUT_S:g} s (drift up to "
            f"{hold_drift_m(config, RECOMMENDED_GUID_TIMEOUT_S):.1f} m): param set GUID_TIMEOUT {RECOMMENDED_GUID_TIMEOUT_S:g}"
        )
    report.add("GUID_TIMEOUT", PASS, text)


WATCHDOG_SCRIPT = Path(__file__).resolve().parent / "stwind_watchdog.lua"
"""The autopilot-side watchdog the deploy guide installs (docs/arducopter.md#companion-watchdog)."""


def watchdog(report: CheckReport, vehicle) -> None:
    """The companion watchdog script: present (its parameters answer) or not. Its absence
    is no FAIL (stock ArduCopter flies the companion), but the drift after a link loss is
    then the wind's."""
    timeout_s, mode = vehicle.probe_param("STW_WD_TMO"), vehicle.probe_param("STW_WD_MODE")
    if timeout_s is None or mode is None:
        report.add(
            "companion watchdog",
            INFO,
            "not installed: after a link loss the vehicle flies the last target for GUID_TIMEOUT, then levels "
            "and drifts with its speed and the wind (7.6 m in a 5 s cut in a 5 m/s wind, 3 kg frame)",
            f"copy {WATCHDOG_SCRIPT} to APM/scripts/ on the autopilot and set SCR_ENABLE 1 (reboot): it "
            "brakes 0.3 s after the last setpoint (1.75 m in the same cut)",
        )
        return
    report.add(
        "companion watchdog",
        PASS,
        f"installed: mode {int(mode)} ({mode_name(int(mode))}) {timeout_s:.2g} s after the last setpoint in GUIDED; "
        "the companion lands when the link is back",
    )


MOTOR_PARAMS = ("MOT_THST_HOVER", "MOT_HOVER_LEARN", "MOT_THST_EXPO", "MOT_SPIN_ARM", "MOT_SPIN_MIN", "MOT_SPIN_MAX")
"""What the autopilot knows of its motors (AP_MotorsMulticopter), read and shown by ``check``."""


def profile(report: CheckReport, config, vehicle) -> None:
    """The vehicle profile against what the autopilot knows: MOT_THST_HOVER (as learned in
    flight with MOT_HOVER_LEARN) gives the thrust-to-weight the thrust mapping flies with."""
    values = {name: vehicle.try_read_param(name) for name in MOTOR_PARAMS}
    shown = ", ".join(f"{n} {v:g}" for n, v in values.items() if v is not None) or "none readable"
    v, lim = config.vehicle, config.limits
    text = (
        f"mass {v.mass_kg:g} kg, thrust limits {lim.thrust_min_n:.1f}-{lim.thrust_max_n:.1f} N "
        f"(vehicle.thrust_to_weight {v.thrust_to_weight:.2f}); autopilot: {shown}"
    )
    hover = values["MOT_THST_HOVER"]
    if hover is None or not 0.0 < hover < 1.0:
        report.add(
            "vehicle profile",
            INFO,
            text + f"; no hover throttle: the thrust scale is learned from {DEFAULT_HOVER_THROTTLE:g} in flight",
        )
        return
    twr = 1.0 / hover  # the mixer's thrust is linear in the throttle (MOT_THST_EXPO linearizes the motors)
    text += f"; MOT_THST_HOVER implies thrust-to-weight {twr:.2f} (max thrust {twr * v.weight_n:.1f} N)"
    if twr < MIN_THRUST_TO_WEIGHT:
        report.add(
            "vehicle profile",
            FAIL,
            text + f" < {MIN_THRUST_TO_WEIGHT:g}: too little thrust to climb or lean into wind",
            f"check vehicle.mass_kg ({v.mass_kg:g} kg) is the take-off mass; if it is, the vehicle "
            f"is overloaded (or MOT_THST_HOVER is wrong: learn it with MOT_HOVER_LEARN 2 in a hover)",
        )
        return
    if lim.thrust_max_n > twr * v.weight_n:
        text += (
            f"; limits.thrust_max {lim.thrust_max_n:.1f} N is above it (the autopilot caps the throttle at 1: "
            f"vehicle.thrust_to_weight {twr:.2f} would match)"
        )
    report.add("vehicle profile", PASS, text)


def angle_max(report: CheckReport, config, vehicle) -> None:
    angle = vehicle.read_angle_max_rad()
    if angle is None:
        report.add("ANGLE_MAX", FAIL, "neither ANGLE_MAX nor ATC_ANGLE_MAX is readable", "check the firmware")
        return
    mass = config.vehicle.mass_kg
    alarm = WindAlarm.from_config(config, angle).alarm_force_n
    capacity = land_capacity_n(mass, angle)
    own = land_capacity_n(mass, config.limits.angle_max_rad)
    how = (
        f"alarm.alarm_fraction {config.alarm.alarm_fraction:g}"
        if config.alarm.relative
        else f"alarm.alarm_force_n {alarm:g} N"
    )
    text = (
        f"{math.degrees(angle):.0f} deg: LAND holds {capacity:.1f} N (m g tan ANGLE_MAX, m {mass:g} kg); "
        f"wind alarm at {alarm:.2f} N = {alarm / capacity * 100:.0f} % of it ({how})"
    )
    if alarm > CAPACITY_MARGIN * capacity:
        if config.alarm.relative:
            fix = f"set alarm.alarm_fraction to {CAPACITY_MARGIN:g} or less (and alarm.warn_fraction below it)"
        else:
            needed = math.degrees(math.atan(alarm / (CAPACITY_MARGIN * mass * GRAVITY_M_S2)))
            fix = (
                f"raise ANGLE_MAX to {math.ceil(needed)} deg or more if the vehicle has the thrust (ANGLE_MAX "
                f"{math.ceil(needed) * 100} cdeg; ATC_ANGLE_MAX on 4.7), or lower alarm.alarm_force_n to "
                f"{CAPACITY_MARGIN * capacity:.1f} N, or remove alarm.warn_force_n / alarm.alarm_force_n to "
                "use fractions of this capacity"
            )
        report.add(
            "ANGLE_MAX",
            FAIL,
            text + f" (> {CAPACITY_MARGIN * 100:.0f} %): after the alarm, LAND may not hold against that wind",
            fix,
        )
        return
    if alarm > own:
        report.add(
            "ANGLE_MAX",
            FAIL,
            text + f", above the {own:.1f} N the companion itself holds at limits.angle_max_deg "
            f"{config.limits.angle_max_deg:g}: the track is lost before the alarm",
            f"raise limits.angle_max_deg to {math.ceil(math.degrees(math.atan(alarm / (mass * GRAVITY_M_S2))))} "
            "deg or more, or lower the alarm level",
        )
        return
    report.add("ANGLE_MAX", PASS, text)
