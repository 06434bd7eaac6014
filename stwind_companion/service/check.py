"""``stwind-companion check``: the preflight report, never arming.

Each item PASSes or FAILs with a line saying how to fix it; INFO items only report.
In order:

- interpreter (the ``Requires-Python`` of the installed package) and library versions;
- config: ``default.yaml`` plus the user file load and validate;
- log folder: ``logging.log_dir`` exists or can be made, and a file can be written;
- signing key: ``mavlink.signing_key_file`` readable by the owner only (else refused);
- link and heartbeat: the autopilot's HEARTBEAT from ``mavlink.target_system`` (a
  heartbeat from another sysid is named), ArduPilot;
- MAVLink 2 on the autopilot's messages, and signing: signed with our key when one is
  configured; the autopilot not signing when none is (it would drop our commands);
- message rates: the streams requested as ``run`` does (SET_MESSAGE_INTERVAL, ACK
  checked), then measured over ``service.check_rate_window_s`` of vehicle time (from
  ``time_boot_ms``, so any simulator speed-up measures the same); the required ones
  (ATTITUDE, LOCAL_POSITION_NED, EKF_STATUS_REPORT) pass at
  ``service.check_min_rate_fraction`` of the configured rate;
- EKF: the newest EKF_STATUS_REPORT has ``supervisor.ekf_required_flags``, no
  CONST_POS_MODE / UNINITIALIZED / GPS_GLITCHING, and variances below FS_EKF_THRESH;
- the loop latency by TIMESYNC (telemetry stamp -> autopilot, vehicle time) against
  ``link.latency_max_s``;
- GUID_OPTIONS bit 3 (docs/arducopter.md#set_attitude_target), GUID_TIMEOUT with the drift it allows and the
  recommended 0.5 s (the vehicle flies the last target that long);
- the vehicle profile against what the autopilot knows (MOT_THST_HOVER as learned, MOT_THST_EXPO,
  MOT_SPIN_*): the thrust-to-weight 1 / MOT_THST_HOVER must be at least 1.2
  (docs/method.md#vehicle-profile);
- ANGLE_MAX such that the wind alarm level (by default a fraction of it) is at most 75 % of the LAND
  capacity m g tan(ANGLE_MAX), and within what the companion holds at its own tilt limit
  (docs/method.md#wind-alarm).

Timeouts are vehicle seconds through a :class:`~stwind_companion.mavlink.VehicleClock`
(``--time-scale N`` against a simulator at speed-up N).
"""

from __future__ import annotations

import importlib.metadata
import json
import logging
import math
import re
import shutil
import sys
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

from stwind_companion.alarm import WindAlarm
from stwind_companion.app.runner import DEFAULT_HOVER_THROTTLE, POLL_S
from stwind_companion.app.supervisor import CAPACITY_MARGIN
from stwind_companion.config import THRUST_TO_WEIGHT_RANGE, ConfigError, load_config
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.mavlink import (
    CommandFailed,
    EngageRefused,
    LinkError,
    VehicleClock,
    VehicleLink,
    load_signing_key,
)
from stwind_companion.mavlink.link import mavutil
from stwind_companion.mavlink.modes import mode_name
from stwind_companion.mavlink.vehicle import STREAMS, land_capacity_n

log = logging.getLogger(__name__)

PASS, FAIL, INFO = "PASS", "FAIL", "INFO"
LIBRARIES = ("stwind-companion", "pymavlink", "numpy", "PyYAML", "fastcrc", "lxml", "matplotlib")
EKF_BAD_FLAGS = 128 | 1024 | 32768
"""CONST_POS_MODE, UNINITIALIZED (autotest wait_ekf_happy) and GPS_GLITCHING (reference 5)."""
FS_EKF_THRESH_DEFAULT = 0.8
MIN_THRUST_TO_WEIGHT = THRUST_TO_WEIGHT_RANGE[0]


@dataclass
class CheckItem:
    name: str
    status: str
    detail: str
    fix: str | None = None


@dataclass
class CheckReport:
    url: str
    items: list[CheckItem] = field(default_factory=list)

    def add(self, name: str, status: str, detail: str, fix: str | None = None) -> CheckItem:
        item = CheckItem(name, status, detail, fix)
        self.items.append(item)
        (log.warning if status == FAIL else log.debug)("check %s: %s %s", name, status, detail)
        return item

    def item(self, name: str) -> CheckItem | None:
        return next((i for i in self.items if i.name == name), None)

    @property
    def failures(self) -> list[CheckItem]:
        return [i for i in self.items if i.status == FAIL]

    @property
    def ok(self) -> bool:
        return not self.failures

    def text(self) -> str:
        lines = [f"stwind-companion check: {self.url}"]
        for i in self.items:
            lines.append(f"  {i.status:<4}  {i.name:<24} {i.detail}")
            if i.fix:
                lines.append(f"  {'':<4}  {'':<24} fix: {i.fix}")
        passed = sum(i.status == PASS for i in self.items)
        verdict = "ready to fly" if self.ok else "NOT ready to fly"
        lines.append(f"check: {passed} passed, {len(self.failures)} failed: {verdict}")
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {"url": self.url, "ok": self.ok, "items": [asdict(i) for i in self.items]}


class _Traffic:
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


def run_check(
    config_path=None,
    url: str | None = None,
    *,
    time_scale: float = 1.0,
    heartbeat_timeout_s: float | None = None,
    rate_window_s: float | None = None,
) -> CheckReport:
    """The whole preflight report (see the module docstring); never arms, never changes a mode."""
    report = CheckReport(url or "(mavlink.connect)")
    _environment(report)
    try:
        config = load_config(config_path)
    except ConfigError as exc:
        report.add(
            "config",
            FAIL,
            str(exc),
            "correct the file named in the message (every key is commented in config/default.yaml)",
        )
        return report
    report.url = url or config.mavlink.connect
    sources = " + ".join(config.source_files)
    report.add(
        "config",
        PASS,
        f"valid: {sources}; engage {config.supervisor.engage}, controller "
        f"{config.controller.name}, mission {config.mission.name}",
    )
    _log_folder(report, config)
    if not _signing_key(report, config):
        return report
    traffic = _Traffic()
    vehicle = _connect(
        report,
        config,
        report.url,
        VehicleClock(time_scale),
        traffic,
        heartbeat_timeout_s or config.service.check_heartbeat_timeout_s,
    )
    if vehicle is None:
        return report
    try:
        _rates(report, config, vehicle, traffic, rate_window_s or config.service.check_rate_window_s)
        _protocol(report, config, vehicle, traffic)  # after the rate window: judged on all its messages
        _ekf(report, config, vehicle, traffic)
        _guid_options(report, config, vehicle)
        _guid_timeout(report, config, vehicle)
        _watchdog(report, vehicle)
        _latency(report, config, vehicle)
        _profile(report, config, vehicle)
        _angle_max(report, config, vehicle)
        s = vehicle.decoder.status
        report.add(
            "vehicle", INFO, f"{s.mode}, {'ARMED' if s.armed else 'disarmed'} (check never arms or changes modes)"
        )
    finally:
        vehicle.close()
    return report


# --- the host ------------------------------------------------------------------------------


def _environment(report: CheckReport) -> None:
    running = ".".join(map(str, sys.version_info[:3]))
    try:
        needed = importlib.metadata.metadata("stwind-companion")["Requires-Python"] or ""
    except importlib.metadata.PackageNotFoundError:
        needed = ""
    match = re.fullmatch(r"\s*>=\s*(\d+)\.(\d+)\s*", needed)
    where = f"Python {running} ({sys.executable})"
    if match is None:
        report.add("interpreter", INFO, f"{where}; package metadata not found (not installed with pip?)")
    elif sys.version_info[:2] >= (int(match[1]), int(match[2])):
        report.add("interpreter", PASS, f"{where}, needs {needed.strip()}")
    else:
        report.add(
            "interpreter",
            FAIL,
            f"{where}, needs {needed.strip()}",
            "install Python 3.11 (e.g. `uv python install 3.11`) and a venv with it (README)",
        )
    versions = []
    for name in LIBRARIES:
        try:
            versions.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name} not installed")
    report.add("libraries", INFO, ", ".join(versions))


def _log_folder(report: CheckReport, config) -> None:
    folder = Path(config.logging.log_dir).expanduser().absolute()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".check-", delete=True) as probe:
            probe.write(b"stwind-companion check\n")
            probe.flush()
        free_gb = shutil.disk_usage(folder).free / 1e9
    except OSError as exc:
        report.add(
            "log folder",
            FAIL,
            f"{folder}: cannot write: {exc.strerror or exc}",
            f"create it for the service user (`sudo install -d -o stwind -g stwind {folder}`; the unit's "
            "LogsDirectory= makes /var/log/stwind-companion), or set logging.log_dir",
        )
        return
    report.add("log folder", PASS, f"{folder} writable, {free_gb:.1f} GB free")


def _split_fix(message: str) -> tuple[str, str | None]:
    """The MAVLink layer's errors end in "fix: ..." (or "Fix: ..."): detail and fix apart."""
    match = re.search(r"[;.]?\s*\b[Ff]ix:\s*", message)
    if match is None:
        return message, None
    return message[: match.start()], message[match.end() :]


def _signing_key(report: CheckReport, config) -> bool:
    path = config.mavlink.signing_key_file
    if not path:
        report.add("signing key", INFO, "none (mavlink.signing_key_file is empty): unsigned link")
        return True
    try:
        load_signing_key(path)
    except LinkError as exc:
        text, fix = _split_fix(str(exc))
        report.add(
            "signing key",
            FAIL,
            text,
            (fix + "; " if fix else "") + "the service user (stwind) must own "
            "it; it holds the 32-byte key, raw or as 64 hex digits",
        )
        return False
    report.add("signing key", PASS, f"{path}: 32-byte key, readable by its owner only")
    return True


# --- the vehicle ---------------------------------------------------------------------------


def _connect(report: CheckReport, config, url: str, clock: VehicleClock, traffic: _Traffic, timeout_s: float):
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


def _protocol(report: CheckReport, config, vehicle, t: _Traffic) -> None:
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
    else:  # an autopilot that signs was refused in _connect
        report.add("signing", PASS, "unsigned on both sides (signing optional; mavlink.signing_key_file empty)")


def _rates(report: CheckReport, config, vehicle, t: _Traffic, window_s: float) -> None:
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
        if now is not None and now >= next_probe_s:  # loop latency, judged in _latency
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
        elif measured >= config.service.check_min_rate_fraction * wanted:
            report.add(f"rate {name}", PASS, text)
        else:
            report.add(f"rate {name}", FAIL, text, _rate_fix(name))
    report.add("other rates", INFO, f"over {elapsed:.1f} s: " + (", ".join(optional) or "none requested"))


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


def _ekf(report: CheckReport, config, vehicle, traffic: _Traffic) -> None:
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


def _guid_options(report: CheckReport, config, vehicle) -> None:
    try:
        value = vehicle.check_guid_options(set_if_missing=False)
    except EngageRefused as exc:
        if config.mavlink.set_guid_options:
            report.add("GUID_OPTIONS", PASS, "bit 3 (8) missing; `run` sets it on connect (mavlink.set_guid_options)")
        else:
            report.add("GUID_OPTIONS", FAIL, *_split_fix(str(exc)))
        return
    except CommandFailed as exc:
        report.add("GUID_OPTIONS", FAIL, f"not readable: {exc}", "Copter 4.1 or newer is needed (GUID_OPTIONS bit 3)")
        return
    report.add("GUID_OPTIONS", PASS, f"{value}: bit 3 (8) set, SET_ATTITUDE_TARGET.thrust is thrust")


LATENCY_PROBE_PERIOD_S = 0.25
"""Vehicle seconds between TIMESYNC probes during the rate window."""


def _latency(report: CheckReport, config, vehicle) -> None:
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


RECOMMENDED_GUID_TIMEOUT_S = 0.5
"""GUID_TIMEOUT the deploy guide sets: how long ArduCopter flies the last
SET_ATTITUDE_TARGET after the link goes quiet before it levels (docs/arducopter.md#guided-timeout)."""


def hold_drift_m(config, seconds: float) -> float:
    """Worst drift from holding one command for ``seconds``: a target at the companion's
    tilt limit accelerates the vehicle at g tan(angle_max), 1/2 a t^2 off its path."""
    return 0.5 * GRAVITY_M_S2 * math.tan(config.limits.angle_max_rad) * seconds**2


def _guid_timeout(report: CheckReport, config, vehicle) -> None:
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


def _watchdog(report: CheckReport, vehicle) -> None:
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


def _profile(report: CheckReport, config, vehicle) -> None:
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


def _angle_max(report: CheckReport, config, vehicle) -> None:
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


def report_json(report: CheckReport) -> str:
    return json.dumps(report.as_dict(), indent=2)


__all__ = ["CheckItem", "CheckReport", "run_check", "report_json"]
