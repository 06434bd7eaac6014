"""Fakes for the supervisor's unit tests: a vehicle interface and a point-mass plant.

:class:`FakeVehicle` implements what :class:`~stwind_companion.app.supervisor.Supervisor`
uses of :class:`~stwind_companion.mavlink.vehicle.VehicleLink`, with a real
:class:`TelemetryDecoder` fed real pymavlink messages, and a crude autopilot around a
point mass: in GUIDED the last SET_ATTITUDE_TARGET is flown (attitude reached at once,
thrust = value x true T_max / cos(tilt), ArduCopter's angle boost); NAV_TAKEOFF climbs at
1 m/s; LAND/LOITER hold or descend kinematically. The true hover throttle differs from
the reported one, as on the fake autopilot and real ArduCopter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from stwind_companion.frames import GRAVITY_M_S2, thrust_axis_ned
from stwind_companion.mavlink import TelemetryChecks, TelemetryDecoder, TxStatus
from stwind_companion.mavlink.link import mavutil

mav = mavutil.mavlink
DT = 0.02


@dataclass
class FakeTx:
    description: str
    status: TxStatus = TxStatus.DONE
    error: str | None = None
    acked: bool = False

    @property
    def pending(self) -> bool:
        return self.status is TxStatus.PENDING

    def cancel(self, reason: str) -> None:
        if self.pending:
            self.status = TxStatus.FAILED
            self.error = f"{self.description}: cancelled ({reason})"


@dataclass
class Plant:
    mass_kg: float
    true_hover: float
    position: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    velocity: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    attitude: tuple = (0.0, 0.0, 0.0)
    thrust_n: float = 0.0
    wind_n: tuple = (0.0, 0.0)
    climb_to: float | None = None  # NAV_TAKEOFF target altitude (m)

    @property
    def max_thrust_n(self) -> float:
        return self.mass_kg * GRAVITY_M_S2 / self.true_hover

    def fly_setpoint(self, sp) -> None:
        self.climb_to = None
        self.attitude = (sp.roll, sp.pitch, sp.yaw)
        self.thrust_n = sp.thrust_normalized * self.max_thrust_n / max(0.1, math.cos(sp.tilt))

    def step(self, mode: int, armed: bool, dt: float = DT) -> None:
        on_ground = self.position[2] >= 0.0
        if not armed:
            self.velocity = [0.0, 0.0, 0.0]
            return
        if (
            mode in (4, 20)
            and self.climb_to is None
            and not (on_ground and self.thrust_n < self.mass_kg * GRAVITY_M_S2)
        ):
            e = thrust_axis_ned(*self.attitude)
            acc = [-(self.thrust_n / self.mass_kg) * e[i] for i in range(3)]
            acc[2] += GRAVITY_M_S2
            acc[0] += self.wind_n[0] / self.mass_kg
            acc[1] += self.wind_n[1] / self.mass_kg
            for i in range(3):
                self.velocity[i] += acc[i] * dt
                self.position[i] += self.velocity[i] * dt
        else:
            # the autopilot's own controller: hold horizontally, climb (take-off) or descend (LAND)
            vz = 0.0
            if mode in (4, 20) and self.climb_to is not None and -self.position[2] < self.climb_to:
                vz = -1.0
            elif mode == 9:
                vz = 0.5
            self.velocity = [0.0, 0.0, vz]
            self.position[2] += vz * dt
            self.attitude = (math.atan2(self.wind_n[1], self.mass_kg * GRAVITY_M_S2) * 1.0, 0.0, self.attitude[2])
            self.thrust_n = self.mass_kg * GRAVITY_M_S2
        if self.position[2] > 0.0:
            self.position[2] = 0.0
            self.velocity = [0.0, 0.0, 0.0]


class FakeVehicle:
    """The supervisor's vehicle interface over a point-mass plant."""

    def __init__(self, config, true_hover: float = 0.36, start_altitude_m: float = 0.0):
        self.decoder = TelemetryDecoder(TelemetryChecks.from_config(config))
        self.plant = Plant(config.vehicle.mass_kg, true_hover, position=[0.0, 0.0, -start_altitude_m])
        self.t = 10.0
        self.mode = 0
        self.armed = False
        self.ekf_flags = 831
        self.setpoints: list = []  # (vehicle time, setpoint)
        self.texts: list = []  # (severity, text)
        self.mode_requests: list = []  # (vehicle time, custom mode, confirmed?)
        self.named: list = []
        self.refuse_modes: set = set()
        self.slow_modes: set = set()
        self.pending_tx: list = []
        self.submitted: list = []  # transactions never answered (see submit)
        self.arm_refusals = 0  # how many arm attempts fail first
        self.autopilot_disarms_on_touchdown = True
        self.touchdown_at: float | None = None

    # --- interface used by the supervisor ---------------------------------------------

    def probe_latency(self) -> None:
        """A link without delay: the probe is answered at once, at the vehicle's time."""
        stamp = self.decoder.time_boot_s
        if stamp is not None:
            self.decoder.latency.on_timesync(int(round(stamp * 1e9)) + 1, self.decoder.latency.new_probe(stamp))

    def now(self) -> float:
        return self.t

    def submit(self, tx):
        """A transaction this stand-in never answers (e.g. reading a parameter the
        autopilot does not have: ArduPilot stays silent)."""
        self.submitted.append(tx)
        return tx

    def set_mode(self, custom_mode: int):
        self.mode_requests.append((self.t, custom_mode, True))
        if custom_mode in self.refuse_modes:
            return FakeTx(f"set mode {custom_mode}", TxStatus.FAILED, f"set mode {custom_mode}: FAILED")
        if custom_mode in self.slow_modes:  # not yet taken: the test decides what happens
            tx = FakeTx(f"set mode {custom_mode}", TxStatus.PENDING)
            self.pending_tx.append(tx)
            return tx
        self.mode = custom_mode
        self.heartbeat()  # a real SetMode is DONE only once a heartbeat shows the mode
        return FakeTx(f"set mode {custom_mode}")

    def arm(self):
        if self.arm_refusals > 0:
            self.arm_refusals -= 1
            return FakeTx("arm", TxStatus.FAILED, "arm: FAILED (autopilot said: PreArm: Need Position Estimate)")
        self.armed = True
        self.heartbeat()
        return FakeTx("arm")

    def disarm(self, force: bool = False):
        self.armed = False
        self.heartbeat()
        return FakeTx("disarm (forced)" if force else "disarm")

    def takeoff(self, altitude_m: float):
        self.plant.climb_to = altitude_m
        return FakeTx("takeoff")

    def send_setpoint(self, sp, time_boot_ms: int) -> None:
        self.setpoints.append((self.t, sp))
        if self.mode in (4, 20):
            self.plant.fly_setpoint(sp)

    def send_statustext(self, severity: str, text: str) -> None:
        self.texts.append((severity, text))

    def send_named_float(self, time_boot_ms: int, name: str, value: float) -> None:
        self.named.append((name, value))

    # --- test driving ------------------------------------------------------------------

    def heartbeat(self) -> None:
        base = 1 | 16 | 64 | (128 if self.armed else 0)
        self.decoder.handle(mav.MAVLink_heartbeat_message(2, 3, base, self.mode, 3, 3), self.t)
        self.decoder.handle(mav.MAVLink_ekf_status_report_message(self.ekf_flags, 0, 0, 0, 0, 0), self.t)

    def sample(self, attitude_override=None, position_offset=(0.0, 0.0, 0.0)):
        """Advance the plant one period and return the decoder's sample (or None)."""
        self.plant.step(self.mode, self.armed)
        self.t += DT
        if self.mode == 9 and self.armed and self.plant.position[2] >= 0.0:
            if self.touchdown_at is None:
                self.touchdown_at = self.t
            elif self.autopilot_disarms_on_touchdown and self.t - self.touchdown_at > 2.0:
                self.armed = False
        ms = int(round(self.t * 1000))
        roll, pitch, yaw = attitude_override or self.plant.attitude
        self.decoder.handle(mav.MAVLink_attitude_message(ms, roll, pitch, yaw, 0.0, 0.0, 0.0), self.t)
        p = [a + b for a, b in zip(self.plant.position, position_offset)]
        return self.decoder.handle(mav.MAVLink_local_position_ned_message(ms, *p, *self.plant.velocity), self.t)


def run(sup, vehicle: FakeVehicle, seconds: float, every_heartbeat: int = 50, until=None, **sample_kw):
    """Step the supervisor for ``seconds`` of vehicle time (heartbeat at 1 Hz by default)."""
    n = int(round(seconds / DT))
    for k in range(n):
        if k % every_heartbeat == 0:
            vehicle.heartbeat()
            sup.step(None)
        sup.step(vehicle.sample(**sample_kw))
        if sup.done or (until is not None and until()):
            return k + 1
    return n
