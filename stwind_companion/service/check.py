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

The items live by what they read: the host (:mod:`.check_host`), the link and the
autopilot's messages (:mod:`.check_link`), the autopilot's parameters
(:mod:`.check_autopilot`); the report is :mod:`.check_report`.

Timeouts are vehicle seconds through a :class:`~stwind_companion.mavlink.VehicleClock`
(``--time-scale N`` against a simulator at speed-up N).
"""

from __future__ import annotations

from stwind_companion.config import ConfigError, load_config
from stwind_companion.mavlink import VehicleClock
from stwind_companion.service import check_autopilot, check_host, check_link
from stwind_companion.service.check_autopilot import hold_drift_m
from stwind_companion.service.check_report import FAIL, INFO, PASS, CheckItem, CheckReport, report_json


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
    check_host.environment(report)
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
    check_host.log_folder(report, config)
    if not check_host.signing_key(report, config):
        return report
    traffic = check_link.Traffic()
    vehicle = check_link.connect(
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
        check_link.rates(report, config, vehicle, traffic, rate_window_s or config.service.check_rate_window_s)
        check_link.protocol(report, config, vehicle, traffic)  # after the rate window: judged on all its messages
        check_link.ekf(report, config, vehicle, traffic)
        check_autopilot.guid_options(report, config, vehicle)
        check_autopilot.guid_timeout(report, config, vehicle)
        check_autopilot.watchdog(report, vehicle)
        check_link.latency(report, config, vehicle)
        check_autopilot.profile(report, config, vehicle)
        check_autopilot.angle_max(report, config, vehicle)
        s = vehicle.decoder.status
        report.add(
            "vehicle", INFO, f"{s.mode}, {'ARMED' if s.armed else 'disarmed'} (check never arms or changes modes)"
        )
    finally:
        vehicle.close()
    return report


__all__ = ["FAIL", "INFO", "PASS", "CheckItem", "CheckReport", "hold_drift_m", "report_json", "run_check"]
