"""The link's items of ``stwind-companion check``: heartbeat, MAVLink version and signing,
message rates, the EKF's status and the loop latency, from the autopilot's own messages."""

from __future__ import annotations

import math

from stwind_companion.app.runner import POLL_S
from stwind_companion.mavlink import EngageRefused, LinkError, VehicleClock, VehicleLink
from stwind_companion.mavlink.link import mavutil
from stwind_companion.mavlink.vehicle import STREAMS
from stwind_companion.service.check_report import FAIL, INFO, PASS, CheckReport

EKF_BAD_FLAGS = 128 | 1024 | 32768
"""CONST_POS_MODE, UNINITIALIZED (autotest wait_ekf_happy) and GPS_GLITCHING (the EKF rejecting its GPS)."""
FS_EKF_THRESH_DEFAULT = 0.8


class Traffic:
    """Message hook: protocol and signing of the autopilot's messages, counts, newest EKF report."""

    def __init__(self):
        self.total = 0
        self.mavlink1 = 0
        self.signed = 0
        self.counts: dict[str, int] = {}
        self.named_values: set[str] = set()
        self.ekf = None
        self.counting = False

    def __call__(self, msg) -> None:
        self.total += 1
        buf = msg.get_msgbuf()
        if buf and buf[0] != mavutil.mavlink.PROTOCOL_MARKER_V2:
            self.mavlink1 += 1
        elif msg.get_header().incompat_flags & mavutil.mavlink.MAVLINK_IFLAG_SIGNED:
            self.signed += 1
        kind = msg.get_type()
        if kind == "EKF_STATUS_REPORT":
            self.ekf = msg
        if self.counting:
            self.counts[kind] = self.counts.get(kind, 0) + 1
            if kind == "NAMED_VALUE_FLOAT":
                self.named_values.add(str(msg.name))


def connect(report: CheckReport, config, url: str, clock: VehicleClock, traffic: Traffic, timeout_s: float):
    try:
        vehicle = VehicleLink.open(config, url, clock=clock)
    except LinkError as exc:
        report.add(
            "link",
            FAIL,
            str(exc),
            "check --connect (e.g. udpin:127.0.0.1:14550); a running "
            "stwind-companion service holds that port: `sudo systemctl stop stwind-companion` first",
        )
        return None
    vehicle.message_hooks.append(traffic)
    try:
        vehicle.wait_heartbeat(timeout_s)
        failure = None
    except (LinkError, EngageRefused) as exc:
        failure = exc
    signs_unanswered = traffic.signed > 0 and not config.mavlink.signing_key_file
    if signs_unanswered:
        report.add(
            "signing",
            FAIL,
            f"the autopilot signs its messages ({traffic.signed} of {traffic.total}) but "
            "mavlink.signing_key_file is empty: it drops unsigned commands",
            "put the key it was given (SETUP_SIGNING) in a file owned by stwind, mode 600, and set "
            "mavlink.signing_key_file",
        )
    elif failure is not None:
        report.add(
            "heartbeat",
            FAIL,
            str(failure),
            "the autopilot must send MAVLink to this URL: on Navio2 "
            "`-C udp:127.0.0.1:14550` in /etc/default/arducopter (not -A: SERIAL0 takes unsigned "
            "commands); its MAV_SYSID (SYSID_THISMAV before 4.7) = mavlink.target_system",
        )
    if signs_unanswered or failure is not None:
        vehicle.close()
        return None
    s = vehicle.decoder.status
    mav_type = mavutil.mavlink.enums["MAV_TYPE"].get(s.mav_type)
    state = mavutil.mavlink.enums["MAV_STATE"].get(s.system_status)
    report.add(
        "heartbeat",
        PASS,
        f"sysid {vehicle.link.target_system} (mavlink.target_system): ArduPilot "
        f"{mav_type.name if mav_type else s.mav_type}, {s.mode}, {'armed' if s.armed else 'disarmed'}, "
        f"{state.name if state else s.system_status}",
    )
    return vehicle


def protocol(report: CheckReport, config, vehicle, t: Traffic) -> None:
    if t.mavlink1:
        report.add(
            "MAVLink version",
            FAIL,
            f"{t.mavlink1} of {t.total} autopilot messages are MAVLink 1",
            "set SERIALn_PROTOCOL = 2 (MAVLink 2) for the companion's port",
        )
    else:
        report.add("MAVLink version", PASS, f"MAVLink 2 ({t.total} messages)")
    signing = vehicle.link.conn.mav.signing
    if config.mavlink.signing_key_file:
        if signing.goodsig_count > 0:
            report.add(
                "signing",
                PASS,
                f"signed with our key: {signing.goodsig_count} good signatures, {signing.badsig_count} bad",
            )
        else:
            report.add(
                "signing",
                FAIL,
                "a key is configured but no message carried a good signature",
                "give the autopilot the same key (SETUP_SIGNING, e.g. MAVProxy `signing setup KEY`)",
            )
    else:  # an autopilot that signs was refused in connect
        report.add("signing", PASS, "unsigned on both sides (signing optional; mavlink.signing_key_file empty)")


def rates(report: CheckReport, config, vehicle, t: Traffic, window_s: float) -> None:
    rates = config.mavlink.streams
    setup = vehicle.setup_streams(rates)
    t.counting = True
    start = vehicle.decoder.time_boot_s
    wall_deadline = vehicle.now() + 3.0 * window_s + 2.0
    elapsed = 0.0
    next_probe_s = -math.inf
    while elapsed < window_s and vehicle.now() < wall_deadline:
        vehicle.pump(POLL_S)
        now = vehicle.decoder.time_boot_s
        if now is not None and now >= next_probe_s:  # loop latency, judged in latency
            vehicle.probe_latency()
            next_probe_s = now + LATENCY_PROBE_PERIOD_S
        if start is None:
            start = now
        elif now is not None:
            elapsed = now - start
    t.counting = False
    if elapsed <= 0.0:
        report.add(
            "message rates",
            FAIL,
            "no timestamped telemetry (time_boot_ms) arrived",
            "check the autopilot's stream set-up; SET_MESSAGE_INTERVAL results: "
            + ", ".join(f"{k} {v}" for k, v in setup.interval_result.items()),
        )
        return
    optional = []
    for key, (name, _, _, required) in STREAMS.items():
        wanted = getattr(rates, key)
        if wanted <= 0.0:
            continue
        count = t.counts.get(name, 0)
        if name == "NAMED_VALUE_FLOAT":
            count /= max(1, len(t.named_values))  # one message per simulator truth value
        measured = count / elapsed
        text = f"{measured:.1f} Hz of {wanted:g} Hz (SET_MESSAGE_INTERVAL {setup.interval_result.get(name, '-')})"
        if not required:
            optional.append(f"{name} {measured:.1f}/{wanted:g} Hz")
        elif rate_ok(count, elapsed, wanted, config.service.check_min_rate_fraction):
            report.add(f"rate {name}", PASS, text)
        else:
            report.add(f"rate {name}", FAIL, text, _rate_fix(name))
    report.add("other rates", INFO, f"over {elapsed:.1f} s: " + (", ".join(optional) or "none requested"))


def rate_ok(count: float, window_s: float, wanted_hz: float, min_fraction: float) -> bool:
    """Whether ``count`` messages in ``window_s`` (vehicle s) are at least ``min_fraction``
    of ``wanted_hz``. The window starts at any phase of the stream, so a full-rate stream
    may show one message fewer than rate x window (a 1 Hz stream: 2 in 3 s): that one
    is allowed for, or slow streams would fail on short windows."""
    return count + 1.0 >= min_fraction * wanted_hz * window_s


def _rate_fix(name: str) -> str:
    if name == "LOCAL_POSITION_NED":
        return (
            "ArduCopter sends it only once the EKF has a position (see EKF); else lower "
            "mavlink.streams.*, use a faster link, or zero the SRn_*/MAVn_* stream-rate parameters"
        )
    return (
        "a slow link (57600 baud carries ~5.7 kB/s: use 921600) or stream-rate parameters SRn_* / MAVn_* "
        "overriding the request (set them to 0); or lower mavlink.streams.*"
    )


def _flag_names(flags: int) -> str:
    """EKF_STATUS_FLAGS bits by their pymavlink names (the enum's single-bit entries)."""
    names = mavutil.mavlink.enums["EKF_STATUS_FLAGS"]
    bits = [b for b in sorted(names) if b & (b - 1) == 0 and flags & b]
    return "|".join(names[b].name.removeprefix("EKF_") for b in bits) or "none"


def ekf(report: CheckReport, config, vehicle, traffic: Traffic) -> None:
    ekf = traffic.ekf
    required = config.supervisor.ekf_required_flags
    if ekf is None:
        report.add("EKF", FAIL, "no EKF_STATUS_REPORT received", "request it: mavlink.streams.ekf_status_report_hz > 0")
        return
    thresh = vehicle.try_read_param("FS_EKF_THRESH")
    thresh = thresh if thresh is not None and thresh > 0 else FS_EKF_THRESH_DEFAULT
    flags = int(ekf.flags)
    problems = []
    if flags & required != required:
        problems.append(f"missing {_flag_names(required & ~flags)}")
    if flags & EKF_BAD_FLAGS:
        problems.append(f"bad {_flag_names(flags & EKF_BAD_FLAGS)}")
    variances = {
        "velocity": ekf.velocity_variance,
        "horizontal position": ekf.pos_horiz_variance,
        "vertical position": ekf.pos_vert_variance,
        "compass": ekf.compass_variance,
    }
    high = [f"{k} {v:.2f}" for k, v in variances.items() if not v < thresh]
    if high:
        problems.append(f"variance {', '.join(high)} not below FS_EKF_THRESH {thresh:g}")
    text = f"flags 0x{flags:x} ({_flag_names(flags)})"
    if problems:
        report.add(
            "EKF",
            FAIL,
            f"{text}: {'; '.join(problems)}",
            "wait for a 3D GPS fix and 'EKF3 IMU0 is using GPS' (outdoors, ~1 min after boot), check the "
            "compass and vibration; then re-run check",
        )
    else:
        report.add("EKF", PASS, f"{text}, variances below FS_EKF_THRESH {thresh:g}")


LATENCY_PROBE_PERIOD_S = 0.25
"""Vehicle seconds between TIMESYNC probes during the rate window."""


def latency(report: CheckReport, config, vehicle) -> None:
    lat = vehicle.decoder.latency
    limit = config.link.latency_max_s
    start = vehicle.decoder.time_boot_s or 0.0
    wall_deadline = vehicle.now() + 10.0
    while len(lat.samples) < 3 and vehicle.now() < wall_deadline:  # answers still on their way
        vehicle.pump(POLL_S)
        now = vehicle.decoder.time_boot_s or 0.0
        if now - start > 2.0:
            break
        if len(lat.samples) == 0 and now - start > 0.5:
            vehicle.probe_latency()
            start = now
    if lat.median_s is None:
        report.add(
            "loop latency",
            FAIL,
            "no TIMESYNC answer from the autopilot",
            "the autopilot must answer TIMESYNC (ArduPilot does on every MAVLink output)",
        )
        return
    text = (
        f"{lat.median_s * 1000:.0f} ms (median of {len(lat.samples)} TIMESYNC probes: telemetry stamp to the "
        f"autopilot having our message, vehicle time), limit link.latency_max_s {limit * 1000:.0f} ms"
    )
    if lat.median_s <= limit:
        report.add("loop latency", PASS, text)
    else:
        report.add(
            "loop latency",
            FAIL,
            text + ": the laws would limit-cycle, `run` will not engage",
            "use a faster link to the autopilot (a UART at 921600 or UDP on the companion itself, not a "
            "radio), or compensate it (controller.latency_compensation: measured) and raise link.latency_max_s",
        )
