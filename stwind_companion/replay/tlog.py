"""MAVLink telemetry logs (.tlog) -> :class:`FlightLog`, through pymavlink.

Only the autopilot's own messages count (the first HEARTBEAT from something that is
neither a GCS nor an onboard controller names it), so a companion's or a ground
station's log both work. Channels, stamped with the vehicle's time_boot_ms (messages
without a time field take the newest time_boot_ms received before them):

- velocity: LOCAL_POSITION_NED vx/vy/vz; attitude: ATTITUDE roll/pitch/yaw;
- thrust, by ``replay.tlog_thrust_source`` (``auto`` takes the first present):
  ATTITUDE_TARGET.thrust (ArduCopter echoes throttle_in there, the value a companion
  sent in thrust mode) with the angle boost ArduCopter applies at the measured tilt,
  through :class:`~stwind_companion.control.thrust.ThrustMapping`; SERVO_OUTPUT_RAW
  (motor PWMs through the MOT_THST_EXPO curve, see :mod:`.motors`); VFR_HUD.throttle
  (throttle_out in whole percent);
- mode and armed from HEARTBEAT; flying from EXTENDED_SYS_STATE.landed_state when sent,
  else from HEARTBEAT.system_status (ArduCopter: ACTIVE in flight, STANDBY landed);
- parameters from PARAM_VALUE (MOT_THST_HOVER, motor curve, SIM_WIND_*, ...);
- the true wind force, where the fake autopilot published it (:data:`TRUE_FORCE_NAMES`).

MAVLink frames carry a checksum, so damage only loses messages (BAD_DATA, counted).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from stwind_companion import frames
from stwind_companion.control.thrust import ThrustMapping
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.replay.capture import captured_output
from stwind_companion.replay.motors import MOTOR_FUNCTIONS, MotorCurve, vfr_hud_throttle_out
from stwind_companion.replay.series import (
    MAX_SPEED_M_S,
    Channel,
    FlightLog,
    LogError,
    StepSignal,
    hover_throttle,
    make_channel,
)

log = logging.getLogger(__name__)

ML = mavutil.mavlink
NOT_A_VEHICLE = (ML.MAV_TYPE_GCS, ML.MAV_TYPE_ONBOARD_CONTROLLER)
TIMED = {
    "ATTITUDE",
    "LOCAL_POSITION_NED",
    "ATTITUDE_TARGET",
    "GLOBAL_POSITION_INT",
    "SERVO_OUTPUT_RAW",
    "NAMED_VALUE_FLOAT",
}
WANTED = TIMED | {"HEARTBEAT", "VFR_HUD", "PARAM_VALUE", "EXTENDED_SYS_STATE"}
THRUST_SOURCES = ("attitude_target", "servo_output_raw", "vfr_hud")
TRUE_FORCE_NAMES = ("SIM_WF_N", "SIM_WF_E")
"""NAMED_VALUE_FLOAT pair in which the fake autopilot (``sitl``) publishes the simulator's
true wind force (N, NED), both with one time_boot_ms: a replay's known truth."""


def read_tlog(path: Path, replay_config) -> FlightLog:
    records, warnings = read_records(path)
    return flight_from_records(path, records, replay_config, warnings)


def read_records(path: Path) -> tuple[dict[str, list[tuple[float, object]]], list[str]]:
    """(vehicle time s, message) of the WANTED types from the autopilot, and warnings.

    Each source's untimed messages take that source's newest time stamp; the autopilot is
    chosen once the whole log is read (its PARAM_VALUEs may come before its HEARTBEAT).
    """
    by_source: dict[tuple[int, int], dict[str, list]] = {}
    now_s: dict[tuple[int, int], float] = {}
    vehicle = None
    warnings: list[str] = []
    printed: list[str] = []
    bad = 0
    last_end = 0
    with captured_output(printed):
        try:
            conn = mavutil.mavlogfile(str(path), robust_parsing=True)
        except Exception as exc:  # noqa: BLE001 - pymavlink raises anything on a non-log
            raise LogError(f"{path}: not a readable telemetry log ({type(exc).__name__}: {exc})") from exc
        try:
            while (msg := conn.recv_msg()) is not None:
                last_end = conn.f.tell()
                kind = msg.get_type()
                if kind == "BAD_DATA":
                    bad += 1
                    continue
                if kind not in WANTED:
                    continue
                src = (msg.get_srcSystem(), msg.get_srcComponent())
                if (
                    vehicle is None
                    and kind == "HEARTBEAT"
                    and msg.autopilot != ML.MAV_AUTOPILOT_INVALID
                    and msg.type not in NOT_A_VEHICLE
                ):
                    vehicle = src
                if kind in TIMED:
                    now_s[src] = (
                        frames.us_to_s(msg.time_usec)
                        if kind == "SERVO_OUTPUT_RAW"
                        else frames.ms_to_s(msg.time_boot_ms)
                    )
                stamp = now_s.get(src)
                # before the source's first time stamp only its parameters are of use
                if stamp is not None or kind == "PARAM_VALUE":
                    by_source.setdefault(src, {}).setdefault(kind, []).append((stamp, msg))
        except Exception as exc:  # noqa: BLE001 - a damaged log may break the parser anywhere
            log.debug("tlog parse stopped", exc_info=True)
            warnings.append(f"reading stopped ({type(exc).__name__}: {exc}); using what was read")
        # records are an 8-byte time stamp and one MAVLink frame: bytes after the last
        # complete frame are the start of a record the file lost
        leftover = path.stat().st_size - last_end
        if leftover > 0:
            warnings.append(
                f"the log ends inside a record ({leftover} bytes after the last complete message): truncated"
            )
    if bad:
        warnings.append(f"skipped {bad} damaged MAVLink frames (bad checksum or framing)")
    if vehicle is None:
        raise LogError(f"{path}: no autopilot HEARTBEAT in the log, so no vehicle to replay")
    records = {name: by_source[vehicle].get(name, []) for name in WANTED}
    return records, warnings


def _times(recs) -> np.ndarray:
    return np.array([t for t, _ in recs], dtype=float)


def flight_from_records(path: Path, records: dict[str, list], replay_config, warnings: list[str]) -> FlightLog:
    """Assemble the channels; raises :class:`LogError` naming what is missing."""
    params = {m.param_id: float(m.param_value) for _, m in records.get("PARAM_VALUE", [])}
    jump = replay_config.max_gap_s
    att = records.get("ATTITUDE", [])
    if not att:
        raise LogError(f"{path}: no attitude: the log has no ATTITUDE messages from the autopilot")
    attitude = make_channel(
        _times(att), [[m.roll, m.pitch, m.yaw] for _, m in att], "ATTITUDE", -7.0, 7.0, jump, warnings
    )
    lpn = records.get("LOCAL_POSITION_NED", [])
    if not lpn:
        raise LogError(
            f"{path}: no velocity: the log has no LOCAL_POSITION_NED messages (sent once the EKF has a position)"
        )
    velocity = make_channel(
        _times(lpn),
        [[m.vx, m.vy, m.vz] for _, m in lpn],
        "LOCAL_POSITION_NED",
        -MAX_SPEED_M_S,
        MAX_SPEED_M_S,
        jump,
        warnings,
    )
    hover, _ = hover_throttle(path, params, replay_config, warnings)
    thrust = _thrust(path, records, params, replay_config, attitude, hover, warnings)
    return FlightLog(
        path=path,
        format="tlog",
        velocity=velocity,
        attitude=attitude,
        thrust_ratio=thrust,
        mode=_mode(records.get("HEARTBEAT", [])),
        armed=_armed(records.get("HEARTBEAT", [])),
        flying=_flying(records, warnings),
        params=params,
        hover_throttle=float(hover),
        warnings=warnings,
        true_force=_true_force(records.get("NAMED_VALUE_FLOAT", []), jump, warnings),
    )


def _true_force(named_values, jump: float, warnings: list[str]) -> Channel | None:
    """Pairs of TRUE_FORCE_NAMES sent at one time stamp -> (fx, fy) samples."""
    north_name, east_name = TRUE_FORCE_NAMES
    times, values = [], []
    north = None
    for t, m in named_values:
        name = m.name.rstrip("\x00") if isinstance(m.name, str) else m.name.decode(errors="replace").rstrip("\x00")
        if name == north_name:
            north = (t, m.value)
        elif name == east_name and north is not None and north[0] == t:
            times.append(t)
            values.append((north[1], m.value))
    if not times:
        return None
    return make_channel(
        np.array(times), np.array(values), f"NAMED_VALUE_FLOAT {north_name}/{east_name}", -1e4, 1e4, jump, warnings
    )


def _thrust(path, records, params, replay_config, attitude: Channel, hover: float, warnings) -> Channel:
    wanted = replay_config.tlog_thrust_source
    names = THRUST_SOURCES if wanted == "auto" else (wanted,)
    present = [n for n in names if records.get(n.upper())]
    if not present:
        raise LogError(
            f"{path}: no thrust: the log has no {' / '.join(n.upper() for n in names)} messages from the autopilot"
        )
    name = present[0]
    recs = records[name.upper()]
    t = _times(recs)
    jump = replay_config.max_gap_s
    if name == "attitude_target":
        # ThrustMapping with a unit weight turns the normalized value into T / (m g); its
        # boost is ArduCopter's, at the measured tilt (ArduCopter's fade of the boost for
        # inverted flight starts at 84 deg of tilt and is left out)
        mapping = ThrustMapping.from_hover_throttle(1.0 / GRAVITY_M_S2, hover)
        boost = _param(params, "ATC_ANGLE_BOOST", 1.0, warnings=None) != 0.0
        roll = np.interp(t, attitude.time_s, attitude.values[:, 0])
        pitch = np.interp(t, attitude.time_s, attitude.values[:, 1])
        # throttle_in goes negative on the ground; the motors clamp it to 0..1
        ratio = [
            mapping.from_normalized(min(1.0, max(0.0, m.thrust)), frames.tilt_angle(r, p), boost)
            for (_, m), r, p in zip(recs, roll, pitch)
        ]
        return make_channel(
            t,
            np.array(ratio)[:, None],
            "ATTITUDE_TARGET.thrust (boosted at the measured tilt)",
            0.0,
            20.0,
            jump,
            warnings,
        )
    if name == "servo_output_raw":
        curve = MotorCurve(
            _param(params, "MOT_THST_EXPO", replay_config.param_defaults.mot_thst_expo, warnings),
            _param(params, "MOT_SPIN_MIN", replay_config.param_defaults.mot_spin_min, warnings),
            _param(params, "MOT_SPIN_MAX", replay_config.param_defaults.mot_spin_max, warnings),
            _param(params, "MOT_PWM_MIN", replay_config.param_defaults.mot_pwm_min, warnings, zero_is_unset=True),
            _param(params, "MOT_PWM_MAX", replay_config.param_defaults.mot_pwm_max, warnings, zero_is_unset=True),
        )
        outputs = _motor_outputs(params, replay_config.param_defaults.motor_count, warnings)
        pwm = np.array([[getattr(m, f"servo{n}_raw") for n in outputs] for _, m in recs], dtype=float)
        ratio = curve.thrust_from_pwm(pwm).mean(axis=1) / hover
        return make_channel(
            t,
            ratio[:, None],
            f"SERVO_OUTPUT_RAW servo{outputs[0]}-{outputs[-1]} (MOT_THST_EXPO curve)",
            0.0,
            20.0,
            jump,
            warnings,
        )
    throttle = np.array([m.throttle for _, m in recs], dtype=float)
    ratio = np.where(throttle > 0.0, vfr_hud_throttle_out(throttle), 0.0) / hover
    return make_channel(t, ratio[:, None], "VFR_HUD.throttle (1 % steps)", 0.0, 20.0, jump, warnings)


def _param(params, name: str, default: float, warnings: list[str] | None, zero_is_unset: bool = False) -> float:
    value = params.get(name)
    if value is None or (zero_is_unset and value == 0.0):
        if warnings is not None:
            warnings.append(f"parameter {name} not in the log: assuming {default:g} (config replay.param_defaults)")
        return float(default)
    return float(value)


def _motor_outputs(params, default_count: int, warnings: list[str]) -> list[int]:
    """Servo outputs that drive motors: SERVOn_FUNCTION 33..40, else the first N."""
    outputs = sorted(n for n in range(1, 17) if int(params.get(f"SERVO{n}_FUNCTION", -1)) in MOTOR_FUNCTIONS)
    if outputs:
        return outputs
    warnings.append(
        f"no SERVOn_FUNCTION parameters in the log: assuming motors on servo1-{default_count}"
        " (config replay.param_defaults.motor_count)"
    )
    return list(range(1, default_count + 1))


def _mode(heartbeats) -> StepSignal:
    return StepSignal(
        [t for t, _ in heartbeats],
        [mavutil.mode_mapping_acm.get(m.custom_mode, f"MODE{m.custom_mode}") for _, m in heartbeats],
        "UNKNOWN",
    )


def _armed(heartbeats) -> StepSignal:
    return StepSignal(
        [t for t, _ in heartbeats], [bool(m.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED) for _, m in heartbeats], False
    )


def _flying(records, warnings: list[str]) -> StepSignal:
    ext = records.get("EXTENDED_SYS_STATE", [])
    if ext:
        airborne = (ML.MAV_LANDED_STATE_IN_AIR, ML.MAV_LANDED_STATE_TAKEOFF, ML.MAV_LANDED_STATE_LANDING)
        return StepSignal([t for t, _ in ext], [m.landed_state in airborne for _, m in ext], False)
    times, values = [], []
    for t, m in records.get("HEARTBEAT", []):
        if m.system_status in (ML.MAV_STATE_CRITICAL, ML.MAV_STATE_EMERGENCY):
            continue  # a failsafe says nothing about being airborne: keep the last state
        times.append(t)
        values.append(bool(m.base_mode & ML.MAV_MODE_FLAG_SAFETY_ARMED) and m.system_status == ML.MAV_STATE_ACTIVE)
    if not times:
        warnings.append("no HEARTBEAT with a system status: nothing counts as flying")
    return StepSignal(times, values, False)
