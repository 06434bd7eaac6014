"""One autopilot seen through MAVLink: link + telemetry + pending commands.

:class:`VehicleLink` is what the app's supervisor talks to. ``pump`` receives one message
(or waits up to a timeout), updates the :class:`TelemetryDecoder`, feeds and polls the
pending transactions, and returns the accepted state sample if that message produced one.
Command factories (``set_mode``, ``arm``, ``takeoff`` ...) start confirmed transactions;
the connect-time checks (docs/method.md#thrust-mapping, docs/method.md#wind-alarm) live here too:

- :meth:`wait_heartbeat`: the autopilot's HEARTBEAT from ``target_system`` (a heartbeat
  from another sysid is named in the error);
- :meth:`setup_streams`: MAV_CMD_SET_MESSAGE_INTERVAL per message, ACK checked, falling
  back to REQUEST_DATA_STREAM for the message's group when it is refused or unanswered;
- :meth:`check_guid_options`: bit 3 (8) or refuse with how to fix it (or set it);
- :meth:`read_angle_max_rad`: ANGLE_MAX (cdeg), else ATC_ANGLE_MAX (deg, Copter 4.7);
- :meth:`read_hover_throttle`: MOT_THST_HOVER for the initial thrust mapping.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from stwind_companion.frames import GRAVITY_M_S2, cdeg_to_rad, deg_to_rad
from stwind_companion.mavlink import commands
from stwind_companion.mavlink.commands import CommandFailed, Transaction, TxStatus, TxT, run_blocking
from stwind_companion.mavlink.link import LinkError, MavlinkLink, VehicleClock, load_signing_key
from stwind_companion.mavlink.setpoint import AttitudeSetpoint, send_setpoint
from stwind_companion.mavlink.telemetry import TelemetryChecks, TelemetryDecoder, TelemetrySample

log = logging.getLogger(__name__)

GUID_OPTIONS_THRUST_AS_THRUST = 8
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_SEVERITY = {"EMERGENCY": 0, "ALERT": 1, "CRITICAL": 2, "ERROR": 3, "WARNING": 4, "NOTICE": 5, "INFO": 6, "DEBUG": 7}

# message id, REQUEST_DATA_STREAM group (docs/arducopter.md#telemetry-and-streams), required to fly
STREAMS = {
    "attitude_hz": ("ATTITUDE", 30, 10, True),
    "local_position_ned_hz": ("LOCAL_POSITION_NED", 32, 6, True),
    "ekf_status_report_hz": ("EKF_STATUS_REPORT", 193, 12, True),
    "attitude_target_hz": ("ATTITUDE_TARGET", 83, None, False),
    "sys_status_hz": ("SYS_STATUS", 1, 2, False),
    "global_position_int_hz": ("GLOBAL_POSITION_INT", 33, 6, False),
    "sim_truth_hz": ("NAMED_VALUE_FLOAT", 251, None, False),
}


class EngageRefused(RuntimeError):
    """The vehicle is not set up so that the companion may fly it; says how to fix it."""


@dataclass
class StreamReport:
    """Outcome of :meth:`VehicleLink.setup_streams`, per message name."""

    interval_result: dict[str, str] = field(default_factory=dict)  # ACCEPTED / DENIED / no ACK
    fallback_streams: dict[int, float] = field(default_factory=dict)  # REQUEST_DATA_STREAM id -> Hz


class VehicleLink:
    """The supervisor's view of the autopilot."""

    def __init__(self, link: MavlinkLink, decoder: TelemetryDecoder, config):
        self.link = link
        self.decoder = decoder
        self.clock: VehicleClock = link.clock
        m = config.mavlink
        self.command_timeout_s = m.command_timeout_s
        self.command_retries = m.command_retries
        self.mode_confirm_timeout_s = m.mode_confirm_timeout_s
        self.param_timeout_s = m.param_timeout_s
        self.active: list[Transaction] = []
        self.message_hooks: list = []
        self.last_setpoint: AttitudeSetpoint | None = None
        self.setpoints_sent = 0

    @classmethod
    def open(cls, config, url: str | None = None, tlog_path=None, clock: VehicleClock | None = None) -> VehicleLink:
        m = config.mavlink
        key = load_signing_key(m.signing_key_file) if m.signing_key_file else None
        link = MavlinkLink(
            url or m.connect,
            source_system=m.source_system,
            source_component=m.source_component,
            target_system=m.target_system,
            target_component=m.target_component,
            baud=m.baud,
            heartbeat_rate_hz=m.heartbeat_rate_hz,
            signing_key=key,
            tlog_path=tlog_path,
            clock=clock,
        )
        return cls(link, TelemetryDecoder(TelemetryChecks.from_config(config)), config)

    def close(self) -> None:
        self.link.close()

    # --- the loop ----------------------------------------------------------------------

    def now(self) -> float:
        return self.clock.now()

    def pump(self, timeout_s: float) -> TelemetrySample | None:
        """Handle at most one message (waiting up to ``timeout_s``); its sample, if any."""
        msg = self.link.receive(timeout_s)
        now = self.clock.now()
        sample = None
        if msg is not None:
            sample = self.decoder.handle(msg, now)
            for tx in self.active:
                tx.on_message(msg, now)
            for hook in self.message_hooks:
                hook(msg)
        if self.active:
            for tx in self.active:
                tx.poll(self.link, now)
            self.active = [tx for tx in self.active if tx.pending]
        return sample

    def submit(self, tx: TxT) -> TxT:
        tx.start(self.link, self.clock.now())
        self.active.append(tx)
        return tx

    def execute(self, tx: TxT) -> TxT:
        return run_blocking(self, tx)

    # --- commands ----------------------------------------------------------------------

    def set_mode(self, custom_mode: int) -> Transaction:
        return self.submit(
            commands.SetMode(
                custom_mode, self.command_timeout_s, self.command_retries, self.mode_confirm_timeout_s, self.decoder
            )
        )

    def arm(self) -> Transaction:
        return self.submit(
            commands.ArmDisarm(True, self.command_timeout_s, 0, self.mode_confirm_timeout_s, self.decoder)
        )

    def disarm(self, force: bool = False) -> Transaction:
        return self.submit(
            commands.ArmDisarm(
                False,
                self.command_timeout_s,
                self.command_retries,
                self.mode_confirm_timeout_s,
                self.decoder,
                force=force,
            )
        )

    def takeoff(self, altitude_m: float) -> Transaction:
        return self.submit(commands.takeoff(altitude_m, self.command_timeout_s, self.command_retries))

    def send_setpoint(self, setpoint: AttitudeSetpoint, time_boot_ms: int) -> None:
        send_setpoint(self.link, setpoint, time_boot_ms)
        self.last_setpoint = setpoint
        self.setpoints_sent += 1

    def probe_latency(self) -> None:
        """TIMESYNC right after the newest timestamped message: its answer adds to
        ``decoder.latency``."""
        stamp = self.decoder.time_boot_s
        if stamp is not None:
            self.link.mav.timesync_send(0, self.decoder.latency.new_probe(stamp))

    def send_statustext(self, severity: str, text: str) -> None:
        self.link.send_statustext(MAV_SEVERITY[severity], text)

    def send_named_float(self, time_boot_ms: int, name: str, value: float) -> None:
        self.link.send_named_float(time_boot_ms, name, value)

    # --- connect-time set-up and checks ------------------------------------------------

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Block until the autopilot's HEARTBEAT arrives; LinkError naming what was seen."""
        deadline = self.clock.now() + timeout_s
        while self.decoder.status is None:
            if self.clock.now() >= deadline:
                seen = sorted(self.link.other_systems)
                hint = (
                    f"; heard sysid {', '.join(map(str, seen))}: set mavlink.target_system"
                    if seen
                    else "; check the URL, the autopilot's MAVLink output and the signing key"
                )
                raise LinkError(
                    f"no HEARTBEAT from sysid {self.link.target_system} on {self.link.url} within {timeout_s:g} s{hint}"
                )
            self.pump(0.1)
        status = self.decoder.status
        if self.link.peer_signs and not self.link.signed:
            raise LinkError(
                "the autopilot signs its MAVLink 2 messages, so it drops unsigned commands: "
                "set mavlink.signing_key_file to the key it was given (SETUP_SIGNING)"
            )
        if status.autopilot != MAV_AUTOPILOT_ARDUPILOTMEGA:
            raise EngageRefused(
                f"the vehicle's autopilot type is {status.autopilot}, not ArduPilot (3): "
                "its mode numbers and SET_ATTITUDE_TARGET handling are unknown"
            )
        log.info("autopilot heartbeat: %s, %s", status.mode, "armed" if status.armed else "disarmed")

    def setup_streams(self, rates) -> StreamReport:
        """Request each configured message rate; fall back to REQUEST_DATA_STREAM groups."""
        report = StreamReport()
        for key, (name, msg_id, group, required) in STREAMS.items():
            rate = getattr(rates, key)
            if rate <= 0.0:
                continue
            tx = self.submit(commands.set_message_interval(msg_id, rate, self.command_timeout_s, self.command_retries))
            while tx.pending:
                self.pump(0.05)
            result = commands.MAV_RESULT.get(tx.result, "no ACK") if tx.result is not None else "no ACK"
            report.interval_result[name] = result
            if tx.status is TxStatus.DONE:
                continue
            if group is None:
                (log.warning if required else log.info)("%s: SET_MESSAGE_INTERVAL %s; not available", name, result)
                continue
            log.warning("%s: SET_MESSAGE_INTERVAL %s; falling back to REQUEST_DATA_STREAM %d", name, result, group)
            report.fallback_streams[group] = max(rate, report.fallback_streams.get(group, 0.0))
        for group, rate in report.fallback_streams.items():
            self.link.mav.request_data_stream_send(
                self.link.target_system, self.link.target_component, group, max(1, int(round(rate))), 1
            )
        return report

    def read_param(self, name: str) -> commands.ParamRead:
        return self.execute(commands.ParamRead(name, self.param_timeout_s, self.command_retries))

    def try_read_param(self, name: str) -> float | None:
        try:
            return self.read_param(name).value
        except CommandFailed:
            return None

    def probe_param(self, name: str) -> float | None:
        """A parameter only something optional has (``commands.OptionalParamRead``): its
        absence costs one timeout, no retries and no warning."""
        try:
            return self.execute(commands.OptionalParamRead(name, self.param_timeout_s)).value
        except CommandFailed:
            return None

    def check_guid_options(self, set_if_missing: bool) -> int:
        """GUID_OPTIONS must have bit 3 (docs/arducopter.md#set_attitude_target); refuse, or set it when allowed."""
        read = self.read_param("GUID_OPTIONS")
        assert read.value is not None  # execute returns only a confirmed read, which holds the value
        value = int(read.value)
        if value & GUID_OPTIONS_THRUST_AS_THRUST:
            return value
        if not set_if_missing:
            raise EngageRefused(
                f"GUID_OPTIONS is {value}: without bit 3 (value 8) ArduCopter reads SET_ATTITUDE_TARGET.thrust "
                f"as a climb rate, not thrust. Fix: set GUID_OPTIONS to {value | 8} on the autopilot "
                "(e.g. MAVProxy 'param set GUID_OPTIONS %d'), or set mavlink.set_guid_options: true" % (value | 8)
            )
        new = value | GUID_OPTIONS_THRUST_AS_THRUST
        self.execute(
            commands.ParamSet(
                "GUID_OPTIONS",
                new,
                read.param_type or commands.MAV_PARAM_TYPE_REAL32,
                self.param_timeout_s,
                self.command_retries,
            )
        )
        log.warning("GUID_OPTIONS was %d; set to %d (thrust field read as thrust)", value, new)
        return new

    def read_angle_max_rad(self) -> float | None:
        """ANGLE_MAX (cdeg, Copter <= 4.6), else ATC_ANGLE_MAX (deg, 4.7); None if neither."""
        cdeg = self.try_read_param("ANGLE_MAX")
        if cdeg is not None:
            return cdeg_to_rad(cdeg)
        deg = self.try_read_param("ATC_ANGLE_MAX")
        return deg_to_rad(deg) if deg is not None else None

    def read_hover_throttle(self) -> float | None:
        value = self.try_read_param("MOT_THST_HOVER")
        return value if value is not None and 0.0 < value < 1.0 else None


def land_capacity_n(mass_kg: float, angle_max_rad: float) -> float:
    """Wind force the autopilot's own controller can hold: m g tan(ANGLE_MAX) (docs/method.md#wind-alarm)."""
    return mass_kg * GRAVITY_M_S2 * math.tan(angle_max_rad)
