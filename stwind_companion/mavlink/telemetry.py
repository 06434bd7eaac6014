"""Telemetry decoding: MAVLink messages -> vehicle status and checked state samples.

See docs/method.md#latency. One :class:`TelemetryDecoder` consumes every message from the
autopilot and keeps:

- the newest HEARTBEAT as :class:`VehicleStatus` (mode, armed, system status) with a
  running count, so a caller can ask for "a heartbeat after the ACK";
- EKF_STATUS_REPORT flags, the newest valid ATTITUDE, ATTITUDE_TARGET, STATUSTEXTs and
  NAMED_VALUE_FLOATs;
- on each LOCAL_POSITION_NED, a :class:`~stwind_companion.control.types.VehicleState`
  built with the **newest** ATTITUDE (stepping on each position sample
  rather than waiting for a pair halves the latency), time from ``time_boot_ms``.

A sample is rejected, never flown, when it is not finite, not newer than the last one,
when the attitude is stale, the velocity absurd, or the position jumps away from the
prediction p + v dt. A jump that persists over ``position_reset_samples`` mutually
consistent samples is an EKF position reset: it is accepted and its offset reported, so
the caller can shift its reference instead of flying the vehicle to the old one.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass

from stwind_companion.control.types import VehicleState
from stwind_companion.copter_modes import GUIDED_MODES, CopterMode, mode_name
from stwind_companion.frames import ms_to_s
from stwind_companion.mavlink.latency import LoopLatency

log = logging.getLogger(__name__)

MODE_LAND = CopterMode.LAND
MODE_GUIDED = CopterMode.GUIDED
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
REBOOT_BACKWARDS_S = 5.0
"""time_boot_ms going back by more than this is a reboot of the autopilot, not jitter."""


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """The newest autopilot HEARTBEAT."""

    custom_mode: int
    armed: bool
    system_status: int
    base_mode: int
    mav_type: int
    autopilot: int
    count: int  # heartbeats received so far (this one included)
    received_at: float  # VehicleClock time

    @property
    def mode(self) -> str:
        return mode_name(self.custom_mode)

    @property
    def guided(self) -> bool:
        return self.custom_mode in GUIDED_MODES


@dataclass(frozen=True, slots=True)
class AttitudeSample:
    time_s: float
    roll: float
    pitch: float
    yaw: float
    body_rates: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class TelemetrySample:
    """One accepted state sample; ``position_reset_ned`` is non-zero when it ends a reset."""

    state: VehicleState
    dt_s: float | None  # vehicle time since the previous accepted sample
    received_at: float  # VehicleClock time of arrival
    position_reset_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class TelemetryChecks:
    max_attitude_age_s: float
    max_position_jump_m: float
    max_velocity_m_s: float
    position_reset_samples: int

    @classmethod
    def from_config(cls, config) -> TelemetryChecks:
        c = config.supervisor.checks
        return cls(c.max_attitude_age_s, c.max_position_jump_m, c.max_velocity_m_s, c.position_reset_samples)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


DRIFT_ACCEL_M_S2 = 5.0
"""Largest acceleration (m/s^2) assumed of a vehicle nobody commands (wind on a levelled
vehicle): bounds how far it may be from p + v dt after a gap of dt."""


class TelemetryDecoder:
    """Keeps the vehicle's newest status and turns position messages into samples."""

    def __init__(self, checks: TelemetryChecks):
        self.checks = checks
        self.status: VehicleStatus | None = None
        self.ekf_flags: int | None = None
        self.attitude: AttitudeSample | None = None
        self.attitude_target = None  # newest ATTITUDE_TARGET message
        self.named_values: dict[str, tuple[float, float]] = {}  # name -> (time_s, value)
        self.statustexts: collections.deque[tuple[float, int, str]] = collections.deque(maxlen=50)
        self.rejected: collections.Counter[str] = collections.Counter()
        self.message_counts: collections.Counter[str] = collections.Counter()
        self.last_sample: TelemetrySample | None = None
        self.time_boot_s: float | None = None  # newest vehicle time seen on any message
        self.latency = LoopLatency()
        self._heartbeats = 0
        self._jump_candidates: list[VehicleState] = []
        self._text_chunks: dict[int, list[str]] = {}

    # --- dispatch --------------------------------------------------------------------

    def handle(self, msg, now: float) -> TelemetrySample | None:
        """Consume one message; returns a sample for an accepted LOCAL_POSITION_NED."""
        kind = msg.get_type()
        self.message_counts[kind] += 1
        t_ms = getattr(msg, "time_boot_ms", None)
        if t_ms is not None:
            self.time_boot_s = ms_to_s(t_ms)
        if kind == "LOCAL_POSITION_NED":
            return self._position(msg, now)
        if kind == "ATTITUDE":
            self._attitude(msg)
        elif kind == "HEARTBEAT":
            self._heartbeat(msg, now)
        elif kind == "EKF_STATUS_REPORT":
            self.ekf_flags = int(msg.flags)
        elif kind == "ATTITUDE_TARGET":
            self.attitude_target = msg
        elif kind == "NAMED_VALUE_FLOAT":
            self.named_values[str(msg.name)] = (ms_to_s(msg.time_boot_ms), float(msg.value))
        elif kind == "STATUSTEXT":
            self._statustext(msg, now)
        elif kind == "TIMESYNC":
            self.latency.on_timesync(int(msg.tc1), int(msg.ts1))
        return None

    def _heartbeat(self, msg, now: float) -> None:
        if msg.type in (MAV_TYPE_GCS, MAV_TYPE_ONBOARD_CONTROLLER):
            return  # another component's heartbeat, not the autopilot's
        self._heartbeats += 1
        previous = self.status
        self.status = VehicleStatus(
            int(msg.custom_mode),
            bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            int(msg.system_status),
            int(msg.base_mode),
            int(msg.type),
            int(msg.autopilot),
            self._heartbeats,
            now,
        )
        if previous is None or previous.custom_mode != self.status.custom_mode or previous.armed != self.status.armed:
            log.info("vehicle: %s, %s", self.status.mode, "armed" if self.status.armed else "disarmed")

    def _statustext(self, msg, now: float) -> None:
        text = str(msg.text)
        chunk_id = getattr(msg, "id", 0)
        if chunk_id:
            parts = self._text_chunks.setdefault(chunk_id, [])
            parts.append(text)
            if len(text) == 50:
                return  # more chunks follow
            text = "".join(self._text_chunks.pop(chunk_id))
        self.statustexts.append((now, int(msg.severity), text))
        log.log(logging.WARNING if msg.severity <= 4 else logging.INFO, "autopilot: %s", text)

    def _attitude(self, msg) -> None:
        values = (msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        if not _finite(*values):
            self.rejected["attitude not finite"] += 1
            return
        self.attitude = AttitudeSample(
            ms_to_s(msg.time_boot_ms), msg.roll, msg.pitch, msg.yaw, (msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        )

    # --- the checked state sample ----------------------------------------------------

    def _reject(self, reason: str) -> None:
        n = self.rejected[reason] = self.rejected[reason] + 1
        if n in (1, 10, 100, 1000, 10000):
            # One is routine (streams start out of step); repeated ones are worth a warning.
            log.log(logging.INFO if n == 1 else logging.WARNING, "telemetry sample rejected (%s), %d so far", reason, n)

    def _position(self, msg, now: float) -> TelemetrySample | None:
        t = ms_to_s(msg.time_boot_ms)
        pos = (float(msg.x), float(msg.y), float(msg.z))
        vel = (float(msg.vx), float(msg.vy), float(msg.vz))
        if not _finite(*pos, *vel):
            self._reject("position not finite")
            return None
        if math.hypot(*vel) > self.checks.max_velocity_m_s:
            self._reject("absurd velocity")
            return None
        last = self.last_sample
        if last is not None and t <= last.state.time_s:
            if last.state.time_s - t > REBOOT_BACKWARDS_S:
                log.warning(
                    "vehicle time went back %.1f s: autopilot rebooted; restarting telemetry", last.state.time_s - t
                )
                self.last_sample = last = None
                self._jump_candidates.clear()
            else:
                self._reject("not newer than the previous sample")
                return None
        att = self.attitude
        if att is None or abs(t - att.time_s) > self.checks.max_attitude_age_s:
            self._reject("no fresh attitude")
            return None
        state = VehicleState(t, pos, vel, att.roll, att.pitch, att.yaw, att.body_rates)
        reset = (0.0, 0.0, 0.0)
        if last is not None:
            dt = t - last.state.time_s
            # over a gap the vehicle flew on its own (a levelled vehicle drifts metres in
            # wind): the prediction p + v dt is allowed that much more error
            allowed = self.checks.max_position_jump_m + 0.5 * DRIFT_ACCEL_M_S2 * dt * dt
            if _distance(pos, _predict(last.state, t)) > allowed:
                if not self._continues_jump(state):
                    self._jump_candidates = [state]
                else:
                    self._jump_candidates.append(state)
                if len(self._jump_candidates) < self.checks.position_reset_samples:
                    self._reject("position jump")
                    return None
                first = self._jump_candidates[0]
                before = _predict(last.state, first.time_s)
                reset = tuple(a - b for a, b in zip(first.position_ned, before))  # type: ignore[assignment]
                log.warning(
                    "position reset accepted: offset (%.2f, %.2f, %.2f) m over %d samples",
                    *reset,
                    len(self._jump_candidates),
                )
            self._jump_candidates.clear()
        else:
            dt = None
        sample = TelemetrySample(state, dt, now, reset)
        self.last_sample = sample
        return sample

    def _continues_jump(self, state: VehicleState) -> bool:
        if not self._jump_candidates:
            return False
        prev = self._jump_candidates[-1]
        return _distance(state.position_ned, _predict(prev, state.time_s)) <= self.checks.max_position_jump_m

    # --- queries ---------------------------------------------------------------------

    @property
    def heartbeat_count(self) -> int:
        return self._heartbeats

    def ekf_healthy(self, required_flags: int) -> bool:
        """All ``required_flags`` set, CONST_POS_MODE (128) and UNINITIALIZED (1024) clear."""
        f = self.ekf_flags
        return f is not None and (f & required_flags) == required_flags and not f & (128 | 1024)

    def texts_since(self, since: float) -> list[str]:
        return [text for when, _, text in self.statustexts if when >= since]


def _predict(state: VehicleState, t: float) -> tuple[float, float, float]:
    dt = t - state.time_s
    return tuple(p + v * dt for p, v in zip(state.position_ned, state.velocity_ned))  # type: ignore[return-value]


def _distance(a, b) -> float:
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))
