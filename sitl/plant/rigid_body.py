"""6-DOF rigid body of the quadrotor with a flat ground (docs/method.md#plant).

    m p'' = m g e3 - T R e3 + F_ext          (NED; F_ext = wind force incl. drag, N)
    I w'  = -w x (I w) + tau - w x h_r       (FRD body; tau includes any wind moment)
    q'    = 1/2 q (x) (0, w)                 (q = (w, x, y, z), body -> NED)

h_r = (0, 0, h_z) is the rotors' angular momentum along body z (the optional gyroscopic
term; the quadrotor computes h_z from the rotor speeds and spin directions, see
:mod:`sitl.plant.motors`). I = diag(Ixx, Iyy, Izz) (principal FRD axes).

Integration: classic fixed-step RK4 with the inputs (thrust, torques, external force)
held over the step; the quaternion is renormalised after each step. The step is a
kernel (:mod:`sitl.plant.jit`: compiled with numba when installed) on the body's state
vector, scalar operations only (numpy costs ~1 us per operation on 3-vectors, one
physics step must stay well under 40 us in plain Python). Because the inputs are held, the rates w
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
from sitl.plant.jit import floats, kernel, state_vector
from stwind_companion.frames import GRAVITY_M_S2

# (weight in the velocity sum, weight in the position sum, advance to the next stage as a
# fraction of h) for RK4's four stages.
_RK4_STAGES = ((1.0, 1.0, 0.5), (2.0, 1.0, 0.5), (2.0, 1.0, 1.0), (1.0, 0.0, 0.0))

# The state vector: position, velocity (NED), quaternion (body -> NED), body rates (FRD),
# on the ground (0/1), the last touchdown speed, and the last step's accelerations
# (T/m, then the external and gravity part bx, by, bz) for :attr:`RigidBody.acceleration_ned`.
PX, PY, PZ, VX, VY, VZ, QW, QX, QY, QZ, WX, WY, WZ, ON_GROUND, TOUCHDOWN, KT, BX, BY, BZ = range(19)
STATE_SIZE = 19
# The parameter vector: mass, 1 / (Ixx, Iyy, Izz), Euler's gyroscopic coefficients.
MASS, INV_IX, INV_IY, INV_IZ, GYRO_X, GYRO_Y, GYRO_Z = range(7)


@kernel
def level_quaternion(q) -> tuple[float, float, float, float]:
    """The level attitude (roll = pitch = 0) with the heading of q (w, x, y, z)."""
    w, x, y, z = q
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


@kernel
def settle(s) -> None:
    """Contact with the ground: at z = 0, at rest, level, heading kept."""
    s[PZ] = 0.0
    s[VX] = s[VY] = s[VZ] = 0.0
    s[WX] = s[WY] = s[WZ] = 0.0
    s[QW], s[QX], s[QY], s[QZ] = level_quaternion((s[QW], s[QX], s[QY], s[QZ]))


@kernel
def rigid_body_step(s, p, dt, thrust_n, tau_x, tau_y, tau_z, fx, fy, fz, rotor_momentum_z) -> None:
    """Advance the state vector ``s`` (parameters ``p``) by ``dt``; see :meth:`RigidBody.step`."""
    inv_m = 1.0 / p[MASS]
    kt = thrust_n * inv_m
    bx = fx * inv_m
    by = fy * inv_m
    bz = GRAVITY_M_S2 + fz * inv_m
    s[KT], s[BX], s[BY], s[BZ] = kt, bx, by, bz
    if s[ON_GROUND] != 0.0:
        # Level on the ground the thrust axis is vertical: lift off only if it wins.
        if bz - kt >= 0.0:
            return
        s[ON_GROUND] = 0.0

    ix, iy, iz = p[INV_IX], p[INV_IY], p[INV_IZ]
    cx, cy, cz = p[GYRO_X], p[GYRO_Y], p[GYRO_Z]
    tx, ty, tz = tau_x * ix, tau_y * iy, tau_z * iz
    hx, hy = rotor_momentum_z * ix, rotor_momentum_z * iy
    h = dt
    qw0, qx0, qy0, qz0 = s[QW], s[QX], s[QY], s[QZ]
    wx0, wy0, wz0 = s[WX], s[WY], s[WZ]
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
    vx, vy, vz = s[VX], s[VY], s[VZ]
    s[PX] += h * vx + hh6 * spx
    s[PY] += h * vy + hh6 * spy
    s[PZ] += h * vz + hh6 * spz
    vx += h6 * sax
    vy += h6 * say
    vz += h6 * saz
    s[VX], s[VY], s[VZ] = vx, vy, vz
    qw, qx, qy, qz = qw0 + h6 * sqw, qx0 + h6 * sqx, qy0 + h6 * sqy, qz0 + h6 * sqz
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    s[QW], s[QX], s[QY], s[QZ] = qw * n, qx * n, qy * n, qz * n
    s[WX], s[WY], s[WZ] = wx0 + h6 * swx, wy0 + h6 * swy, wz0 + h6 * swz
    if s[PZ] > 0.0:
        s[TOUCHDOWN] = math.sqrt(vx * vx + vy * vy + vz * vz)
        s[ON_GROUND] = 1.0
        settle(s)


def acceleration_ned(state) -> tuple[float, float, float]:
    """Acceleration (m/s^2, NED) of the body with state vector ``state`` under its last step's inputs."""
    if state[ON_GROUND]:
        return (0.0, 0.0, 0.0)
    kt, bx, by, bz = state[KT], state[BX], state[BY], state[BZ]
    qw, qx, qy, qz = state[QW], state[QX], state[QY], state[QZ]
    return (
        bx - kt * 2.0 * (qx * qz + qw * qy),
        by - kt * 2.0 * (qy * qz - qw * qx),
        bz - kt * (1.0 - 2.0 * (qx * qx + qy * qy)),
    )


def _component(index: int) -> property:
    def get(self) -> float:
        return float(self.state[index])

    def set(self, value: float) -> None:
        self.state[index] = float(value)

    return property(get, set)


class RigidBody:
    """State and integrator of the airframe: SI, NED/FRD, in :attr:`state` (a state vector)."""

    __slots__ = ("mass_kg", "state", "params")

    px, py, pz = _component(PX), _component(PY), _component(PZ)
    vx, vy, vz = _component(VX), _component(VY), _component(VZ)
    qw, qx, qy, qz = _component(QW), _component(QX), _component(QY), _component(QZ)
    wx, wy, wz = _component(WX), _component(WY), _component(WZ)

    def __init__(self, vehicle: VehicleConfig, position_ned, quaternion, on_ground: bool = False):
        self.mass_kg = vehicle.mass_kg
        ixx, iyy, izz = vehicle.inertia_kg_m2
        # Euler's equations for a diagonal inertia: wx' = tx/Ixx + (Iyy - Izz)/Ixx wy wz ...
        self.params = state_vector(
            (self.mass_kg, 1.0 / ixx, 1.0 / iyy, 1.0 / izz, (iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz)
        )
        norm = math.sqrt(sum(float(c) * float(c) for c in quaternion))
        if not math.isfinite(norm) or norm == 0.0:
            raise ValueError(f"rigid body: invalid initial quaternion {quaternion!r}")
        state = [0.0] * STATE_SIZE
        state[PX:VX] = (float(c) for c in position_ned)
        state[QW:WX] = (float(c) / norm for c in quaternion)
        state[ON_GROUND] = 1.0 if on_ground else 0.0
        self.state = state_vector(state)
        if on_ground:
            settle(self.state)

    # --- state access ---------------------------------------------------------------

    @property
    def on_ground(self) -> bool:
        return bool(self.state[ON_GROUND])

    @property
    def touchdown_speed_m_s(self) -> float:
        return float(self.state[TOUCHDOWN])

    @property
    def position_ned(self) -> tuple[float, float, float]:
        return floats(self.state, PX, VX)

    @property
    def velocity_ned(self) -> tuple[float, float, float]:
        return floats(self.state, VX, QW)

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        return floats(self.state, QW, WX)

    @property
    def body_rates(self) -> tuple[float, float, float]:
        return floats(self.state, WX, ON_GROUND)

    @property
    def acceleration_ned(self) -> tuple[float, float, float]:
        """Acceleration (m/s^2, NED) at the current state under the last step's inputs."""
        return acceleration_ned(floats(self.state, 0, STATE_SIZE))

    # --- dynamics -------------------------------------------------------------------

    def step(self, dt: float, thrust_n: float, torque_n_m, force_n, rotor_momentum_z: float = 0.0) -> None:
        """Advance by ``dt`` with thrust (N, along -body z), body torque (N m, FRD), external
        force (N, NED) and rotor angular momentum h_z (N m s) held over the step."""
        tx, ty, tz = torque_n_m
        fx, fy, fz = force_n
        rigid_body_step(self.state, self.params, dt, thrust_n, tx, ty, tz, fx, fy, fz, rotor_momentum_z)
