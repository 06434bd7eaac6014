"""One scripted flight flown the same way against the fake and the real ArduCopter.

A plain ground station (:class:`sitl_client.Client`) takes off in GUIDED, flies
thrust-as-throttle attitude targets, a position target and a velocity target, holds in
wind with both SIM_WIND_T profiles, climbs and LANDs, then takes off and LANDs again in
5 and 12 m/s of wind. Everything the vehicle reports is recorded against its own clock
(``time_boot_ms``), with the start time of every phase, so the parity tests compare
figures computed the same way from both records.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from sitl_client import Client, mavlink

GUIDED, LAND = 4, 9
TAKEOFF_M = 2.0
HIGH_M = 12.0
POS_TARGET_NORTH_M = 10.0
VEL_TARGET_EAST_M_S = 2.0
HOLD_THRUST_GAINS = (0.08, 0.10)
"""Altitude hold of the thrust-as-throttle phase: throttle per metre and per m/s."""

POSITION_ONLY = 0b110111111000  # velocity, acceleration, yaw and yaw rate ignored
VELOCITY_ONLY = 0b110111000111  # position, acceleration, yaw and yaw rate ignored
STREAMS_HZ = {
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 25.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 25.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 5.0,
}
GLITCH_NORTH_M = 5.0
GLITCH_S = 12.0
"""SIM_GPS1_GLTCH_X of 5 m north (in degrees of latitude, as SIM_GPS.cpp adds it), held
past EKF3's 10 s GPS retry time."""


@dataclass
class FlightRecord:
    """What the vehicle said, in vehicle seconds since boot."""

    position: list = field(default_factory=list)  # (t, x, y, z, vx, vy, vz) NED
    attitude: list = field(default_factory=list)  # (t, roll, pitch) rad
    landed_state: list = field(default_factory=list)  # (t, MAV_LANDED_STATE)
    armed: list = field(default_factory=list)  # (t, bool) from HEARTBEAT
    hover_throttle: list = field(default_factory=list)  # (t, MOT_THST_HOVER)
    thrust_sent: list = field(default_factory=list)  # (t, throttle) of the attitude phase
    ekf: list = field(default_factory=list)  # (t, flags, pos_horiz_variance)
    texts: list = field(default_factory=list)  # (t, STATUSTEXT)
    marks: dict = field(default_factory=dict)  # phase name -> vehicle time it began

    def between(self, series: str, t0: float, t1: float) -> list:
        return [row for row in getattr(self, series) if t0 <= row[0] < t1]

    def phase(self, series: str, name: str, after_s: float = 0.0, until_s: float | None = None) -> list:
        """Rows of ``series`` in phase ``name`` (from its start + ``after_s``)."""
        t0 = self.marks[name]
        names = sorted(self.marks, key=self.marks.get)
        nxt = names.index(name) + 1
        t_end = self.marks[names[nxt]] if nxt < len(names) else math.inf
        return self.between(series, t0 + after_s, t_end if until_s is None else min(t_end, t0 + until_s))


class Flight:
    """Drives the vehicle through the phases and records everything it receives."""

    def __init__(self, client: Client):
        self.c = client
        self.rec = FlightRecord()
        self.t = 0.0
        self.sample = None
        self._param_due = 0.0
        receive = client.conn.recv_match

        def recv_match(*args, **kwargs):
            msg = receive(*args, **kwargs)
            if msg is not None:
                self._observe(msg)
            return msg

        client.conn.recv_match = recv_match

    def _observe(self, msg) -> None:
        kind = msg.get_type()
        if msg.get_srcSystem() != 1:
            return
        self.t = max(self.t, getattr(msg, "time_boot_ms", 0) / 1000.0)
        if kind == "LOCAL_POSITION_NED":
            self.sample = msg
            self.rec.position.append((self.t, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))
        elif kind == "ATTITUDE":
            self.rec.attitude.append((self.t, msg.roll, msg.pitch))
        elif kind == "EXTENDED_SYS_STATE":
            self.rec.landed_state.append((self.t, msg.landed_state))
        elif kind == "HEARTBEAT" and msg.type != mavlink.MAV_TYPE_GCS:
            self.rec.armed.append((self.t, bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)))
        elif kind == "EKF_STATUS_REPORT":
            self.rec.ekf.append((self.t, msg.flags, msg.pos_horiz_variance))
        elif kind == "STATUSTEXT":
            self.rec.texts.append((self.t, msg.text))
        elif kind == "PARAM_VALUE" and msg.param_id == "MOT_THST_HOVER":
            self.rec.hover_throttle.append((self.t, msg.param_value))

    def run_for(self, duration_s: float, on_sample=None, until=None, wall_timeout_s: float = 120.0) -> None:
        """Receive for ``duration_s`` of vehicle time (or until ``until()``), answering each
        LOCAL_POSITION_NED with ``on_sample()`` and asking MOT_THST_HOVER every second."""
        t_end = self.t + duration_s
        deadline = time.monotonic() + wall_timeout_s
        while self.t < t_end and not (until is not None and until()):
            if time.monotonic() > deadline:
                raise TimeoutError(f"vehicle clock stuck at {self.t:.1f} s")
            msg = self.c.recv(["LOCAL_POSITION_NED", "HEARTBEAT"], timeout_s=1.0)
            if msg is None:
                continue
            if self.t >= self._param_due:
                self._param_due = self.t + 1.0
                self.c.mav.param_request_read_send(1, 1, b"MOT_THST_HOVER", -1)
            if on_sample is not None and msg.get_type() == "LOCAL_POSITION_NED":
                on_sample()

    def mark(self, name: str) -> None:
        self.rec.marks[name] = self.t

    @property
    def is_armed(self) -> bool:
        return bool(self.rec.armed) and self.rec.armed[-1][1]

    # --- phases ---------------------------------------------------------------------------

    def boot_and_arm(self, ready_text: str = "EKF3 IMU0 is using GPS", after_boot=None) -> None:
        for msg_id, hz in STREAMS_HZ.items():
            self.c.set_rate(msg_id, hz)
        self.run_for(math.inf, until=lambda: any(ready_text in s for s in self.c.texts), wall_timeout_s=180.0)
        if after_boot is not None:
            after_boot(self)
        for msg_id, hz in STREAMS_HZ.items():  # the real one resets rates it had no data for
            self.c.set_rate(msg_id, hz)
        self.arm_in_guided()

    def arm_in_guided(self) -> None:
        for _ in range(20):
            self.c.set_mode(GUIDED)
            if self.c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED:
                return
            self.run_for(1.0)
        raise AssertionError(f"could not arm: {self.c.texts[-5:]}")

    def take_off(self, name: str, altitude_m: float = TAKEOFF_M, duration_s: float = 10.0) -> None:
        self.mark(name)
        result = self.c.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude_m)
        assert result == mavlink.MAV_RESULT_ACCEPTED, (result, self.c.texts[-5:])
        self.run_for(duration_s)

    def thrust_hold(self, name: str, duration_s: float, hover_guess: float) -> None:
        """Level attitude targets with thrust as throttle, an altitude PD loop on top."""
        self.mark(name)
        z_ref = -TAKEOFF_M
        kp, kd = HOLD_THRUST_GAINS

        def answer():
            s = self.sample
            thrust = min(1.0, max(0.0, hover_guess + kp * (s.z - z_ref) + kd * s.vz))
            self.rec.thrust_sent.append((self.t, thrust))
            self.c.attitude((1.0, 0.0, 0.0, 0.0), thrust)

        self.run_for(duration_s, on_sample=answer)

    def position_target(self, name: str, north_m: float, down_m: float, duration_s: float) -> None:
        self.mark(name)
        last = [-math.inf]

        def answer():
            if self.t - last[0] >= 0.5:
                last[0] = self.t
                self.c.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, POSITION_ONLY, north_m, 0.0, down_m, 0, 0, 0, 0, 0, 0, 0, 0
                )

        self.run_for(duration_s, on_sample=answer)

    def velocity_target(self, name: str, east_m_s: float, duration_s: float) -> None:
        self.mark(name)
        last = [-math.inf]

        def answer():
            if self.t - last[0] >= 0.1:
                last[0] = self.t
                self.c.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY, 0, 0, 0, 0.0, east_m_s, 0.0, 0, 0, 0, 0, 0
                )

        self.run_for(duration_s, on_sample=answer)

    def set_param(self, name: str, value: float) -> None:
        got = self.c.set_param(name, value)
        assert got is not None and abs(got - value) < 1e-3, (name, value, got)

    def hold(self, name: str, duration_s: float) -> None:
        self.mark(name)
        self.run_for(duration_s)

    def land(self, name: str, max_s: float, after_touchdown_s: float) -> None:
        """LAND; receive until disarmed (+1 s) or ``after_touchdown_s`` past touchdown."""
        self.mark(name)
        assert self.c.set_mode(LAND) == mavlink.MAV_RESULT_ACCEPTED
        t0 = self.t

        def settled() -> bool:
            if self.t < t0 + 2.0:
                return False
            if not self.is_armed:
                return True
            low = [row[0] for row in self.rec.between("position", t0, math.inf) if row[3] > -0.1]
            return bool(low) and self.t - low[0] > after_touchdown_s

        self.run_for(max_s, until=settled)
        self.run_for(1.0)


def fly(
    client: Client, hover_guess: float, ready_text: str = "EKF3 IMU0 is using GPS", after_boot=None
) -> FlightRecord:
    """The whole flight (about 200 s of vehicle time); ``after_boot(flight)`` once the EKF
    is ready, before arming."""
    f = Flight(client)
    f.boot_and_arm(ready_text, after_boot)
    f.set_param("SIM_WIND_DIR", 270.0)
    f.set_param("SIM_WIND_T", 1)
    f.take_off("takeoff")
    f.thrust_hold("thrust_hold", 30.0, hover_guess)
    f.position_target("pos_target", POS_TARGET_NORTH_M, -TAKEOFF_M, 12.0)
    f.velocity_target("vel_target", VEL_TARGET_EAST_M_S, 5.0)
    f.velocity_target("vel_stop", 0.0, 4.0)
    f.mark("gps_glitch")
    f.set_param("SIM_GPS1_GLTCH_X", math.degrees(GLITCH_NORTH_M / 6378100.0))
    f.run_for(GLITCH_S)
    f.set_param("SIM_GPS1_GLTCH_X", 0.0)
    f.hold("glitch_over", 3.0)
    f.set_param("SIM_WIND_SPD", 5.0)
    f.hold("wind5_t1", 10.0)
    f.set_param("SIM_WIND_T", 0)
    f.hold("wind5_t0", 10.0)
    f.set_param("SIM_WIND_SPD", 0.0)
    f.set_param("SIM_WIND_T", 1)
    f.position_target("climb", POS_TARGET_NORTH_M, -HIGH_M, 8.0)
    f.land("land_calm", 60.0, 8.0)
    for wind in (5.0, 12.0):
        f.set_param("SIM_WIND_SPD", wind)
        if f.is_armed:  # the land detector did not fire
            f.c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        f.arm_in_guided()
        f.take_off(f"takeoff_wind{wind:.0f}", duration_s=8.0)
        f.land(f"land_wind{wind:.0f}", 30.0, 12.0)
    f.mark("end")
    return f.rec


# --- the parity tests -------------------------------------------------------------------------

import pytest  # noqa: E402
from pacing import paced  # noqa: E402
from sitl_client import FAST_BOOT  # noqa: E402

from sitl.ardupilot import ArduCopterSitl  # noqa: E402
from sitl.config import load_sitl_config  # noqa: E402

FAKE_SPEEDUP = paced(10.0)
REAL_SPEEDUP = paced(12.0)
"""A ground station's scripted flight, no companion in the loop: the real firmware keeps
its own pace at 12x (16x too, idle), and every figure below came out as at 8x."""
REAL_BOOT_SPEEDUP = paced(20.0)
"""The real firmware's boot, until its EKF uses GPS: the ground station only listens (and
nothing is asserted of it); then SIM_SPEEDUP (applied from SITL's next frame,
SIM_Aircraft.cpp) to REAL_SPEEDUP for the flight."""
SITL_3KG = Path(__file__).resolve().parent.parent / "config" / "vehicles" / "sitl-plus-3kg.yaml"
HOVER_GUESS = {"fake": 0.37, "real": 0.37}
"""Thrust-as-throttle hover guess of the attitude phase: SITL's 3 kg frame hovers at ~0.366."""


@pytest.fixture(scope="module", params=["fake", pytest.param("real", marks=pytest.mark.real_sitl)])
def record(request, tmp_path_factory):
    """One whole flight per backend, shared by the tests below."""
    if request.param == "fake":
        from sitl.server import FakeAutopilot

        cfg = load_sitl_config(SITL_3KG, overrides={"autopilot": {"boot": dict(FAST_BOOT), "guid_options": 8}})
        with FakeAutopilot(cfg, ["udpin:127.0.0.1:0"], speedup=FAKE_SPEEDUP) as fa:
            return fly(Client(fa.ports[0]), HOVER_GUESS["fake"])
    request.getfixturevalue("real_sitl_netns")
    binary = request.getfixturevalue("arducopter_binary")
    sitl = ArduCopterSitl(
        binary,
        tmp_path_factory.mktemp("parity"),
        {"GUID_OPTIONS": 8, "SIM_WIND_DIR": 270, "SIM_WIND_T": 1},
        speedup=REAL_BOOT_SPEEDUP,
    ).start()
    try:
        return fly(
            Client(sitl.url(0)), HOVER_GUESS["real"], after_boot=lambda f: f.set_param("SIM_SPEEDUP", REAL_SPEEDUP)
        )
    finally:
        sitl.stop()


def _tilt_deg(rows) -> list[float]:
    return [math.degrees(math.acos(math.cos(r) * math.cos(p))) for _, r, p in rows]


def test_takeoff_climb_profile(record):
    rows = record.phase("position", "takeoff")
    t0 = record.marks["takeoff"]
    liftoff = next(t for t, *_, z, _vx, _vy, _vz in rows if z < -0.05)
    reached = next(t for t, *_, z, _vx, _vy, _vz in rows if z < -1.95)
    peak_climb = max(-r[6] for r in rows)
    overshoot = -min(r[3] for r in rows) - TAKEOFF_M
    assert 2.5 < liftoff - t0 < 4.5  # ARMING_DELAY + spool-up + TKOFF_SLEW_TIME ramp
    assert 2.0 < reached - liftoff < 3.8
    assert 0.9 < peak_climb < 1.6  # shaped at WPNAV_ACCEL_Z 1 m/s^2 over 2 m, not WPNAV_SPEED_UP
    assert -0.05 < overshoot < 0.12


def test_position_target_speed_and_overshoot(record):
    rows = record.phase("position", "pos_target")
    t0 = record.marks["pos_target"]
    peak = max(math.hypot(r[4], r[5]) for r in rows)
    within = next(t for t, x, *_ in rows if abs(x - POS_TARGET_NORTH_M) < 0.5)
    overshoot = max(r[1] for r in rows) - POS_TARGET_NORTH_M
    assert 2.8 < peak < 4.2  # jerk-limited at WPNAV_ACCEL 2.5 m/s^2, far below WPNAV_SPEED
    assert 3.5 < within - t0 < 5.0
    assert 0.1 < overshoot < 0.5


def test_velocity_target_rise_and_stop(record):
    rows = record.phase("position", "vel_target")
    t0 = record.marks["vel_target"]
    rise = next(t for t, *_, vy, _vz in rows if vy > 0.9 * VEL_TARGET_EAST_M_S)
    assert 0.8 < rise - t0 < 1.8
    stop = record.phase("position", "vel_stop")
    y_end = stop[0][2]
    assert 0.5 < max(r[2] for r in stop) - y_end < 2.5  # stopping distance at 2 m/s
    assert max(abs(r[5]) for r in stop if r[0] > record.marks["vel_stop"] + 2.0) < 0.2


def test_land_descent_touchdown_and_disarm(record):
    rows = record.phase("position", "land_calm")
    high = [r for r in rows if r[3] < -10.5]
    low = [r for r in rows if -3.0 < r[3] < -0.5]
    assert 1.0 < max(r[6] for r in high) < 1.45  # toward LAND_ALT_LOW on a sqrt curve, below WPNAV_SPEED_DN
    assert sum(r[6] for r in low) / len(low) == pytest.approx(0.5, abs=0.05)  # LAND_SPEED
    touchdown = next(r[0] for r in rows if r[3] > -0.05)
    disarmed = next(t for t, armed in record.phase("armed", "land_calm") if not armed)
    assert 0.5 < disarmed - touchdown < 4.0


def test_land_detector_in_wind(record):
    """5 m/s (12 deg of lean): lands and disarms; 12 m/s (leaning at ANGLE_MAX): the target
    lean keeps the throttle mix up, the land detector never fires, it sits armed."""
    for name, lands in (("land_wind5", True), ("land_wind12", False)):
        rows = record.phase("position", name)
        touchdown = next(r[0] for r in rows if r[3] > -0.05)
        states = record.phase("armed", name)
        disarmed = [t for t, armed in states if not armed]
        if lands:
            assert disarmed and disarmed[0] - touchdown < 4.0, name
        else:
            assert not disarmed and states[-1][0] - touchdown > 8.0, name
            assert all(
                s != mavlink.MAV_LANDED_STATE_ON_GROUND for _, s in record.phase("landed_state", name, after_s=1.0)
            )


def test_gps_glitch_rejected_then_reset_to(record):
    """SIM_GPS1_GLTCH_X 5 m north: outside EKF3's innovation gate, so LOCAL_POSITION_NED
    holds (the test ratio, pos_horiz_variance, above 1), the glitch flag and "GPS Glitch"
    about 1.3 s in; after 10 s of rejection the EKF resets onto the GPS: the position
    jumps 5 m in one step and the vehicle does not fly it."""
    t0 = record.marks["gps_glitch"]
    rows = record.phase("position", "gps_glitch")
    x0 = rows[0][1]
    held = [r[1] for r in rows if r[0] < t0 + 9.5]
    assert max(abs(x - x0) for x in held) < 0.2
    jump = next(r for r in rows if r[1] - x0 > 2.5)
    assert 9.5 <= jump[0] - t0 <= 11.0
    assert 4.5 < max(r[1] for r in rows) - x0 < 5.5
    after = [r[1] for r in rows if r[0] > jump[0] + 0.5]
    assert after and max(abs(x - x0 - GLITCH_NORTH_M) for x in after) < 0.3  # no fly-back
    ratios = [v for t, _, v in record.between("ekf", t0 + 0.5, t0 + 9.0)]
    assert ratios and min(ratios) > 1.0 and max(ratios) < 1.6
    flagged = next(t for t, flags, _ in record.between("ekf", t0, t0 + GLITCH_S) if flags & mavlink.EKF_GPS_GLITCHING)
    assert 1.0 <= flagged - t0 <= 2.0
    text = next(t for t, x in record.texts if t >= t0 and x == "GPS Glitch or Compass error")
    assert 1.0 <= text - t0 <= 2.0


def test_hover_throttle_learning(record):
    """MOT_HOVER_LEARN 2: not learned while thrust-as-throttle targets fly (the desired climb
    rate is not zero), learned with a ~10 s time constant in level position hold."""
    hold = record.phase("hover_throttle", "thrust_hold", after_s=3.0)
    assert abs(hold[-1][1] - hold[0][1]) < 2e-3
    values = record.between("hover_throttle", record.marks["pos_target"], record.marks["climb"])
    start = values[0][1]
    learning = [(t, v) for t, v in values if abs(v - start) > 5e-4]
    final = values[-1][1]
    assert abs(final - start) > 0.01
    t_start = learning[0][0]
    t63 = next(t for t, v in learning if abs(v - start) >= 0.63 * abs(final - start))
    assert 4.0 < t63 - t_start < 20.0


def test_wind_height_profile(record):
    """SIM_WIND_SPD 5 at 2 m: SIM_WIND_T 1 (none) needs about 12 deg of lean, the square-law
    profile (T 0) cuts the wind to sqrt(2/60) of it and the lean to a few degrees."""
    t1 = _tilt_deg(record.phase("attitude", "wind5_t1", after_s=5.0))
    t0 = _tilt_deg(record.phase("attitude", "wind5_t0", after_s=5.0))
    tilt1, tilt0 = sum(t1) / len(t1), sum(t0) / len(t0)
    assert 8.0 < tilt1 < 16.0
    assert tilt0 < 0.25 * tilt1
