"""6-DOF rigid body of the quadrotor with a flat ground (docs/method.md#plant).

    m p'' = m g e3 - T R e3 + F_ext          (NED; F_ext = wind force incl. drag, N)
    I w'  = -w x (I w) + tau - w x h_r       (FRD body; tau includes any wind moment)
    q'    = 1/2 q (x) (0, w)                 (q = (w, x, y, z), body -> NED)

h_r = (0, 0, h_z) is the rotors' angular momentum along body z (the optional gyroscopic
term; the quadrotor computes h_z from the rotor speeds and spin directions, see
:mod:`sitl.plant.motors`). I = diag(Ixx, Iyy, Izz) (principal FRD axes).

Integration: classic fixed-step RK4 with the inputs (thrust, torques, external force)
held over the step; the quaternion is renormalised after each step. The hot path is
plain-float Python on purpose (numpy costs ~1 us per operation on 3-vectors, and one
physics step must stay well under 40 us). Because the inputs are held, the rates w
evolve independently of the attitude and the acceleration depends only on the
attitude, so one RK4 stage needs (q', w', a) only; velocity and position follow from
the stage accelerations exactly as RK4 prescribes (p_next = p + h v + h^2/6 (a1+a2+a3)).

Ground: the plane z = 0 (NED, z down). On touchdown (z crossing 0 downward) the body
stops dead: velocity and rates are zeroed and it sits level with its heading kept. While
on the ground it stays there until the net vertical force points up (thrust beats
weight plus any downward external force); horizontal forces are held by friction.
"""

from __future__ import annotations

import math

from sitl.config import VehicleConfig
from stwind_companion.frames import GRAVITY_M_S2

# (weight in the velocity sum, weight in the position sum, advance to the next stage as a
# fraction of h) for RK4's four stages.
_RK4_STAGES = ((1.0, 1.0, 0.5), (2.0, 1.0, 0.5), (2.0, 1.0, 1.0), (1.0, 0.0, 0.0))


def level_quaternion(q) -> tuple[float, float, float, float]:
    """The level attitude (roll = pitch = 0) with the heading of q (w, x, y, z)."""
    w, x, y, z = q
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


class RigidBody:
    """State and integrator of the airframe; all values plain floats, SI, NED/FRD."""

    __slots__ = (
        "mass_kg",
        "_inv_i",
        "_gyro_c",
        "px",
        "py",
        "pz",
        "vx",
        "vy",
        "vz",
        "qw",
        "qx",
        "qy",
        "qz",
        "wx",
        "wy",
        "wz",
        "on_ground",
        "touchdown_speed_m_s",
        "_accel_inputs",
    )

    def __init__(self, vehicle: VehicleConfig, position_ned, quaternion, on_ground: bool = False):
        self.mass_kg = vehicle.mass_kg
        ixx, iyy, izz = vehicle.inertia_kg_m2
        self._inv_i = (1.0 / ixx, 1.0 / iyy, 1.0 / izz)
        # Euler's equations for a diagonal inertia: wx' = tx/Ixx + (Iyy - Izz)/Ixx wy wz ...
        self._gyro_c = ((iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz)
        self.px, self.py, self.pz = (float(c) for c in position_ned)
        norm = math.sqrt(sum(float(c) * float(c) for c in quaternion))
        if not math.isfinite(norm) or norm == 0.0:
            raise ValueError(f"rigid body: invalid initial quaternion {quaternion!r}")
        self.qw, self.qx, self.qy, self.qz = (float(c) / norm for c in quaternion)
        self.vx = self.vy = self.vz = 0.0
        self.wx = self.wy = self.wz = 0.0
        self.on_ground = bool(on_ground)
        self.touchdown_speed_m_s = 0.0
        self._accel_inputs = (0.0, 0.0, 0.0, 0.0)  # (T/m, bx, by, bz) of the last step
        if self.on_ground:
            self._settle()

    # --- state access ---------------------------------------------------------------

    @property
    def position_ned(self) -> tuple[float, float, float]:
        return (self.px, self.py, self.pz)

    @property
    def velocity_ned(self) -> tuple[float, float, float]:
        return (self.vx, self.vy, self.vz)

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        return (self.qw, self.qx, self.qy, self.qz)

    @property
    def body_rates(self) -> tuple[float, float, float]:
        return (self.wx, self.wy, self.wz)

    @property
    def acceleration_ned(self) -> tuple[float, float, float]:
        """Acceleration (m/s^2, NED) at the current state under the last step's inputs."""
        if self.on_ground:
            return (0.0, 0.0, 0.0)
        kt, bx, by, bz = self._accel_inputs
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        return (
            bx - kt * 2.0 * (qx * qz + qw * qy),
            by - kt * 2.0 * (qy * qz - qw * qx),
            bz - kt * (1.0 - 2.0 * (qx * qx + qy * qy)),
        )

    # --- dynamics -------------------------------------------------------------------

    def step(self, dt: float, thrust_n: float, torque_n_m, force_n, rotor_momentum_z: float = 0.0) -> None:
        """Advance by ``dt`` with thrust (N, along -body z), body torque (N m, FRD), external
        force (N, NED) and rotor angular momentum h_z (N m s) held over the step."""
        inv_m = 1.0 / self.mass_kg
        kt = thrust_n * inv_m
        bx = force_n[0] * inv_m
        by = force_n[1] * inv_m
        bz = GRAVITY_M_S2 + force_n[2] * inv_m
        self._accel_inputs = (kt, bx, by, bz)
        if self.on_ground:
            # Level on the ground the thrust axis is vertical: lift off only if it wins.
            if bz - kt >= 0.0:
                return
            self.on_ground = False

        ix, iy, iz = self._inv_i
        cx, cy, cz = self._gyro_c
        tx, ty, tz = torque_n_m[0] * ix, torque_n_m[1] * iy, torque_n_m[2] * iz
        hx, hy = rotor_momentum_z * ix, rotor_momentum_z * iy
        h = dt
        qw0, qx0, qy0, qz0 = self.qw, self.qx, self.qy, self.qz
        wx0, wy0, wz0 = self.wx, self.wy, self.wz
        qw, qx, qy, qz, wx, wy, wz = qw0, qx0, qy0, qz0, wx0, wy0, wz0
        sqw = sqx = sqy = sqz = swx = swy = swz = sax = say = saz = spx = spy = spz = 0.0
        for weight, pos_weight, advance in _RK4_STAGES:
            # Derivatives at this stage.
            hwx, hwy, hwz = 0.5 * wx, 0.5 * wy, 0.5 * wz
            kqw = -(qx * hwx + qy * hwy + qz * hwz)
            kqx = qw * hwx + qy * hwz - qz * hwy
            kqy = qw * hwy + qz * hwx - qx * hwz
            kqz = qw * hwz + qx * hwy - qy * hwx
            kwx = tx + cx * wy * wz - hx * wy
            kwy = ty + cy * wz * wx + hy * wx
            kwz = tz + cz * wx * wy
            kax = bx - kt * 2.0 * (qx * qz + qw * qy)
            kay = by - kt * 2.0 * (qy * qz - qw * qx)
            kaz = bz - kt * (1.0 - 2.0 * (qx * qx + qy * qy))
            # RK4 weighted sums.
            sqw += weight * kqw
            sqx += weight * kqx
            sqy += weight * kqy
            sqz += weight * kqz
            swx += weight * kwx
            swy += weight * kwy
            swz += weight * kwz
            sax += weight * kax
            say += weight * kay
            saz += weight * kaz
            spx += pos_weight * kax
            spy += pos_weight * kay
            spz += pos_weight * kaz
            # Next stage's attitude and rates.
            a = advance * h
            qw, qx, qy, qz = qw0 + a * kqw, qx0 + a * kqx, qy0 + a * kqy, qz0 + a * kqz
            wx, wy, wz = wx0 + a * kwx, wy0 + a * kwy, wz0 + a * kwz

        h6 = h / 6.0
        hh6 = h * h6
        self.px += h * self.vx + hh6 * spx
        self.py += h * self.vy + hh6 * spy
        self.pz += h * self.vz + hh6 * spz
        self.vx += h6 * sax
        self.vy += h6 * say
        self.vz += h6 * saz
        qw, qx, qy, qz = qw0 + h6 * sqw, qx0 + h6 * sqx, qy0 + h6 * sqy, qz0 + h6 * sqz
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        self.qw, self.qx, self.qy, self.qz = qw * n, qx * n, qy * n, qz * n
        self.wx, self.wy, self.wz = wx0 + h6 * swx, wy0 + h6 * swy, wz0 + h6 * swz
        if self.pz > 0.0:
            self.touchdown_speed_m_s = math.sqrt(self.vx * self.vx + self.vy * self.vy + self.vz * self.vz)
            self.on_ground = True
            self._settle()

    def _settle(self) -> None:
        """Contact with the ground: at z = 0, at rest, level, heading kept."""
        self.pz = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.wx = self.wy = self.wz = 0.0
        self.qw, self.qx, self.qy, self.qz = level_quaternion(self.quaternion)
