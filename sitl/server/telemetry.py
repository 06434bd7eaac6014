"""Telemetry of the fake autopilot: the message builders (the stream tables and schedules: streams.py).

Like ArduCopter 4.7's SITL (measured), nothing but HEARTBEAT (1 Hz), STATUSTEXT, a
TIMESYNC every 10 s and the odd PARAM_VALUE the firmware saves is sent until a client
asks, by MAV_CMD_SET_MESSAGE_INTERVAL (per link, microseconds) or REQUEST_DATA_STREAM
(groups, Hz, per link too); GPS_GLOBAL_ORIGIN and HOME_POSITION go out once, unasked,
when the EKF origin is set. All times are SIM time: ``time_boot_ms`` counts sim milliseconds since boot, which
is how a client knows the simulator's clock at any speed-up or in lock-step.

Frames and units (docs/arducopter.md#telemetry-and-streams): LOCAL_POSITION_NED in m / m/s NED relative to
the EKF origin (the plant's origin, at ground level below the start point), sent only
once the EKF has a position; GLOBAL_POSITION_INT in degE7 / mm AMSL / mm above home /
cm/s; ATTITUDE in rad; ATTITUDE_TARGET echoes the attitude flown and ``thrust`` =
throttle_in; WIND is the true wind (direction it comes FROM, deg) and the NAMED_VALUE_FLOAT
pair ``SIM_WF_N`` / ``SIM_WF_E`` the true wind force (N, NED): simulator truth, for
ground stations and scoring, not something a real vehicle reports.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.server.streams import DEFAULT_INTERVALS_S
from stwind_companion import frames

# Sensor bits of SYS_STATUS (MAV_SYS_STATUS_SENSOR) a GPS quad has.
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
FLIGHT_SW_VERSION = (4 << 24) | (7 << 16) | (0 << 8) | mavlink.FIRMWARE_VERSION_TYPE_DEV
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMPASS_CALIBRATION
)
MG_PER_M_S2 = 1000.0 / frames.GRAVITY_M_S2

BATTERY_MV = 12600
"""SITL's battery (BATT_MONITOR 4, 3S at 12.6 V, full)."""


@dataclass(frozen=True)
class Home:
    """EKF origin (lat, lon deg; ground altitude m AMSL) = the plant's NED origin."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def global_of(self, position_ned) -> tuple[int, int, int]:
        """(lat degE7, lon degE7, alt mm AMSL) of a local NED position."""
        lat, lon = frames.ned_offset_to_latlon(self.lat_deg, self.lon_deg, position_ned[0], position_ned[1])
        return (
            frames.deg_to_dege7(lat),
            frames.deg_to_dege7(lon),
            int(round(frames.m_to_mm(self.alt_m - position_ned[2]))),
        )


class Telemetry:
    """Builds messages from the firmware and plant state (encoder only, no I/O)."""

    def __init__(self, firmware, home: Home, heartbeat_hz: float):
        self.fw = firmware
        self.home = home
        self.default_intervals_s = dict(DEFAULT_INTERVALS_S)
        self.default_intervals_s[mavlink.MAVLINK_MSG_ID_HEARTBEAT] = 1.0 / heartbeat_hz
        self.enc = mavlink.MAVLink(
            None, srcSystem=firmware.config.autopilot.sysid, srcComponent=firmware.config.autopilot.component_id
        )
        self._epoch_us = int(time.time() * 1e6)
        self.builders = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
            mavlink.MAVLINK_MSG_ID_SCALED_IMU: self.scaled_imu,
            mavlink.MAVLINK_MSG_ID_RAW_IMU: self.raw_imu,
            mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE: self.scaled_pressure,
            mavlink.MAVLINK_MSG_ID_POWER_STATUS: self.power_status,
            mavlink.MAVLINK_MSG_ID_MEMINFO: self.meminfo,
            mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: self.mission_current,
            mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: self.nav_controller_output,
            mavlink.MAVLINK_MSG_ID_RC_CHANNELS: self.rc_channels,
            mavlink.MAVLINK_MSG_ID_AHRS: self.ahrs,
            mavlink.MAVLINK_MSG_ID_AHRS2: self.ahrs2,
            mavlink.MAVLINK_MSG_ID_VIBRATION: self.vibration,
            mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: self.battery_status,
            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: self.highres_imu,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.servo_output_raw,
            mavlink.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET: self.attitude_target,
            mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self.position_target_local_ned,
            mavlink.MAVLINK_MSG_ID_WIND: self.wind,
            mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT: self.ekf_status_report,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self.gps_global_origin,
            mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: self.true_wind_force,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
            mavlink.MAVLINK_MSG_ID_TIMESYNC: self.timesync_request,
        }

    def supported(self, msg_id: int) -> bool:
        return msg_id in self.builders

    def build(self, msg_id: int) -> list:
        """The message(s) for ``msg_id`` now; [] when there is nothing to send (yet)."""
        out = self.builders[msg_id]()
        if out is None:
            return []
        return out if isinstance(out, list) else [out]

    # --- helpers ------------------------------------------------------------------------

    @property
    def _ms(self) -> int:
        return self.fw.time_boot_ms

    @property
    def _us(self) -> int:
        return int(round(self.fw.time_boot_s * 1e6))

    def _origin_set(self) -> bool:
        return self.fw.ekf.origin_set(self.fw.time_boot_s)

    # --- builders -----------------------------------------------------------------------

    def heartbeat(self):
        fw = self.fw
        return self.enc.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            fw.base_mode,
            int(fw.mode),
            fw.system_status,
        )

    def statustext(self, severity: int, text: str):
        return self.enc.statustext_encode(severity, text.encode("ascii", "replace")[:50])

    def sys_status(self):
        fw = self.fw
        health = SENSORS
        report = fw.ekf_report
        if not report.attitude_ok or report.velocity_variance > fw.params.ekf_threshold:
            health &= ~mavlink.MAV_SYS_STATUS_AHRS
        if not fw.ekf.arm_ready(fw.time_boot_s):
            health &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
        if not fw.ekf.gps_fix(fw.time_boot_s):
            health &= ~mavlink.MAV_SYS_STATUS_SENSOR_GPS
        return self.enc.sys_status_encode(SENSORS, SENSORS, health, 0, BATTERY_MV, 0, 100, 0, 0, 0, 0, 0, 0)

    def system_time(self):
        return self.enc.system_time_encode(self._epoch_us + self._us, self._ms)

    def gps_raw_int(self):
        fw = self.fw
        t = fw.time_boot_s
        if not fw.ekf.gps_fix(t):
            return self.enc.gps_raw_int_encode(
                self._us, mavlink.GPS_FIX_TYPE_NO_GPS, 0, 0, 0, 65535, 65535, 65535, 65535, 0
            )
        truth = fw.plant.truth
        offset = fw.ekf.gps_offset(t)
        position = tuple(truth.position_ned[i] + offset[i] for i in range(3))
        lat, lon, alt = self.home.global_of(position)
        vn, ve, _ = truth.velocity_ned
        cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0)) % 36000
        return self.enc.gps_raw_int_encode(
            self._us,
            mavlink.GPS_FIX_TYPE_3D_FIX,
            lat,
            lon,
            alt,
            121,
            200,
            int(round(math.hypot(vn, ve) * 100.0)),
            cog,
            10,
        )

    def _imu(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(specific force in FRD m/s^2, body rates rad/s) from the truth."""
        truth = self.fw.plant.truth
        rot = frames.rotation_from_quaternion(truth.quaternion)
        ax, ay, az = truth.acceleration_ned
        specific = (ax, ay, az - frames.GRAVITY_M_S2)
        f = tuple(float(sum(rot[r][c] * specific[r] for r in range(3))) for c in range(3))
        return f, truth.body_rates

    def scaled_imu(self):
        (fx, fy, fz), (wx, wy, wz) = self._imu()
        acc = [int(round(v * MG_PER_M_S2)) for v in (fx, fy, fz)]
        gyro = [int(round(v * 1000.0)) for v in (wx, wy, wz)]
        return self.enc.scaled_imu_encode(self._ms, *acc, *gyro, 0, 0, 0)

    def raw_imu(self):
        """RAW_IMU as ArduPilot fills it: the scaled IMU's mG / mrad/s in a raw message."""
        (fx, fy, fz), (wx, wy, wz) = self._imu()
        acc = [int(round(v * MG_PER_M_S2)) for v in (fx, fy, fz)]
        gyro = [int(round(v * 1000.0)) for v in (wx, wy, wz)]
        return self.enc.raw_imu_encode(self._us, *acc, *gyro, 0, 0, 0)

    def scaled_pressure(self):
        """Barometer: the ISA pressure at the vehicle's true altitude AMSL (hPa), 25 degC."""
        alt_m = self.home.alt_m - self.fw.plant.truth.position_ned[2]
        press_hpa = 1013.25 * (1.0 - 2.25577e-5 * alt_m) ** 5.25588
        return self.enc.scaled_pressure_encode(self._ms, press_hpa, 0.0, 2500)

    def power_status(self):
        return self.enc.power_status_encode(5000, 0, 0)

    def meminfo(self):
        return self.enc.meminfo_encode(0, 65535)

    def mission_current(self):
        return self.enc.mission_current_encode(0)

    def nav_controller_output(self):
        """The built-in controller's target lean; bearings and errors 0 (no waypoint)."""
        ref = self.fw.flown
        roll, pitch, yaw = frames.euler_from_quaternion(ref.quaternion)
        return self.enc.nav_controller_output_encode(
            math.degrees(roll), math.degrees(pitch), int(round(math.degrees(yaw))) % 360, 0, 0, 0.0, 0.0, 0.0
        )

    def rc_channels(self):
        """No RC receiver: 16 channels at 0 (ArduPilot sends what it has; SITL has none)."""
        return self.enc.rc_channels_encode(self._ms, 16, *([0] * 18), 255)

    def ahrs(self):
        return self.enc.ahrs_encode(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def ahrs2(self):
        """The secondary estimate: here the same as the primary one."""
        fw = self.fw
        s = fw.estimate()
        lat, lon, _ = self.home.global_of(s.position_ned)
        return self.enc.ahrs2_encode(s.roll, s.pitch, s.yaw, self.home.alt_m - s.position_ned[2], lat, lon)

    def vibration(self):
        return self.enc.vibration_encode(self._us, 0.0, 0.0, 0.0, 0, 0, 0)

    def battery_status(self):
        voltages = [BATTERY_MV] + [65535] * 9
        return self.enc.battery_status_encode(
            0, mavlink.MAV_BATTERY_FUNCTION_UNKNOWN, mavlink.MAV_BATTERY_TYPE_UNKNOWN, 32767, voltages, 0, -1, -1, 100
        )

    def highres_imu(self):
        (fx, fy, fz), (wx, wy, wz) = self._imu()
        return self.enc.highres_imu_encode(
            self._us, fx, fy, fz, wx, wy, wz, 0.0, 0.0, 0.0, 1013.25, 0.0, 0.0, 25.0, 0b111111
        )

    def attitude(self):
        s = self.fw.estimate()
        wx, wy, wz = s.body_rates
        return self.enc.attitude_encode(self._ms, s.roll, s.pitch, s.yaw, wx, wy, wz)

    def attitude_quaternion(self):
        s = self.fw.estimate()
        q = frames.quaternion_from_euler(s.roll, s.pitch, s.yaw)
        wx, wy, wz = s.body_rates
        return self.enc.attitude_quaternion_encode(self._ms, *q, wx, wy, wz)

    def local_position_ned(self):
        if not self.fw.position_ok:
            return None  # the sender returns early without a position (reference, observed)
        s = self.fw.estimate()
        return self.enc.local_position_ned_encode(self._ms, *s.position_ned, *s.velocity_ned)

    def global_position_int(self):
        fw = self.fw
        if not self._origin_set():
            return self.enc.global_position_int_encode(self._ms, 0, 0, 0, 0, 0, 0, 0, 0)
        s = fw.estimate()
        lat, lon, alt = self.home.global_of(s.position_ned)
        home_z = fw.home_ned[2] if fw.home_ned is not None else 0.0
        vn, ve, vd = (int(round(frames.m_to_cm(v))) for v in s.velocity_ned)
        hdg = int(round(frames.rad_to_cdeg(s.yaw) % 36000.0)) % 36000
        return self.enc.global_position_int_encode(
            self._ms, lat, lon, alt, int(round(frames.m_to_mm(home_z - s.position_ned[2]))), vn, ve, vd, hdg
        )

    def servo_output_raw(self):
        pwm = [int(round(1000.0 + 1000.0 * min(1.0, max(0.0, a)))) for a in self.fw.plant.motor_commands]
        return self.enc.servo_output_raw_encode(self._us % 2**32, 0, *pwm, 0, 0, 0, 0)

    def vfr_hud(self):
        fw = self.fw
        s = fw.estimate()
        vn, ve, vd = s.velocity_ned
        air = fw.plant.wind.air_velocity_ned
        heading = int(round(math.degrees(s.yaw))) % 360
        throttle = int(round(100.0 * fw.flown.throttle_out))
        return self.enc.vfr_hud_encode(
            math.hypot(air[0], air[1]), math.hypot(vn, ve), heading, throttle, self.home.alt_m - s.position_ned[2], -vd
        )

    def attitude_target(self):
        f = self.fw.flown
        return self.enc.attitude_target_encode(self._ms, 0, list(f.quaternion), *f.body_rates, f.throttle_in)

    def position_target_local_ned(self):
        ref = self.fw.position_controller_target
        if ref is None:
            return None
        return self.enc.position_target_local_ned_encode(
            self._ms,
            mavlink.MAV_FRAME_LOCAL_NED,
            2048,
            *ref.position_ned,
            *ref.velocity_ned,
            *ref.acceleration_ned,
            ref.yaw,
            0.0,
        )

    def wind(self):
        wn, we, wd = self.fw.plant.wind.wind_velocity_ned
        speed = math.hypot(wn, we)
        from_deg = math.degrees(math.atan2(-we, -wn)) % 360.0 if speed > 0.0 else 0.0
        return self.enc.wind_encode(from_deg, speed, -wd)

    def true_wind_force(self):
        fx, fy, _ = self.fw.plant.wind_force_n
        return [
            self.enc.named_value_float_encode(self._ms, b"SIM_WF_N", fx),
            self.enc.named_value_float_encode(self._ms, b"SIM_WF_E", fy),
        ]

    def ekf_status_report(self):
        r = self.fw.ekf_report
        return self.enc.ekf_status_report_encode(
            r.flags, r.velocity_variance, r.pos_horiz_variance, r.pos_vert_variance, r.compass_variance, 0.0, 0.0
        )

    def home_position(self):
        fw = self.fw
        if fw.home_ned is None and not self._origin_set():
            return None
        home = fw.home_ned or (0.0, 0.0, 0.0)
        lat, lon, alt = self.home.global_of(home)
        return self.enc.home_position_encode(lat, lon, alt, *home, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self._us)

    def gps_global_origin(self):
        if not self._origin_set():
            return None
        lat, lon, alt = self.home.global_of((0.0, 0.0, 0.0))
        return self.enc.gps_global_origin_encode(lat, lon, alt, self._us)

    def extended_sys_state(self):
        return self.enc.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, self.fw.landed_state)

    def autopilot_version(self):
        ap = self.fw.config.autopilot
        return self.enc.autopilot_version_encode(
            CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5741, ap.sysid
        )

    def timesync_request(self):
        """Unsolicited TIMESYNC (tc1 = 0) as ArduPilot sends it, with sim time in ns."""
        return self.enc.timesync_encode(0, self._us * 1000)

    def timesync_reply(self, ts1: int):
        return self.enc.timesync_encode(self._us * 1000, ts1)

    def param_value(self, name: str, value: float, param_type: int, count: int, index: int):
        return self.enc.param_value_encode(name.encode("ascii"), value, param_type, count, index)
