"""Unit tests of the controller core: observer, laws, mapping, limits."""

import math
import random
import typing

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stwind_companion.config import CONTROLLER_NAMES, load_config
from stwind_companion.control import (
    CONTROLLERS,
    Reference,
    SuperTwistingDifferentiator,
    ThrustMapping,
    ThrustScaleEstimator,
    VehicleState,
    WindObserver,
    make_controller,
    thrust_acceleration_xy,
    tilt_limited_attitude,
)
from stwind_companion.control.laws import Law, SlidingModeAxis
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.registry import Registry

CFG = load_config()
GAINS_L3 = (3 * 3 ** (1 / 3), 1.5 * 3**0.5, 1.1 * 3)


def run_differentiator(b, dt, t_end, gains=GAINS_L3):
    """y' = U + b(t) with a known input U(t); returns [(t, z1 - b(t))]."""
    d = SuperTwistingDifferentiator(gains)
    u = lambda t: 0.7 * math.sin(3 * t)  # noqa: E731  known input, must be cancelled exactly
    y, t, out = 0.0, 0.0, []
    while t < t_end:
        d.update(y, u(t), dt)
        out.append((t, d.z1 - b(t)))
        y += 0.5 * dt * (u(t) + b(t) + u(t + dt) + b(t + dt))  # trapezoid, exact enough
        t += dt
    return out


def test_observer_converges_to_constant_disturbance_in_finite_time():
    errs = run_differentiator(lambda t: 1.5, 0.002, 8.0)
    converged = [t for t, e in errs if abs(e) < 0.01]
    assert converged and converged[0] < 3.0
    assert max(abs(e) for t, e in errs if t > 3.0) < 0.01


def test_observer_tracks_sinusoid_and_is_second_order_accurate():
    b = lambda t: 0.5 + 0.3 * math.sin(t)  # noqa: E731  |b''| = 0.3 < L = 3
    steady = {}
    for dt in (0.02, 0.01):
        errs = run_differentiator(b, dt, 20.0)
        steady[dt] = max(abs(e) for t, e in errs if t > 10.0)
    assert steady[0.02] < 0.005  # 50 Hz: 0.5 % of the 1 m/s^2 scale
    # Livne-Levant update: halving dt cuts the error ~4x (O(dt^2)); explicit Euler gives ~2x.
    assert steady[0.02] / steady[0.01] > 3.0


def test_wind_observer_force_and_deadband():
    obs = WindObserver(1.05, GAINS_L3, GAINS_L3, deadband_n=0.05)
    vx = vy = 0.0
    dt = 0.02
    for _ in range(500):  # 10 s: F = (0.03, 2.0) N on the vehicle at rest in thrust
        obs.update((vx, vy), (0.0, 0.0), dt)
        vx += dt * 0.03 / 1.05
        vy += dt * 2.0 / 1.05
    fx, fy = obs.wind_force_estimate_n
    assert abs(fy - 2.0) < 0.02 and abs(fx - 0.03) < 0.01
    cx, cy = obs.compensation_accel_m_s2
    assert cx == 0.0  # |0.03 N| is under the 0.05 N deadband
    assert abs(cy - 2.0 / 1.05) < 0.02


def test_thrust_acceleration_matches_rotation():
    ax, ay = thrust_acceleration_xy(10.0, 1.0, 0.0, math.radians(-10), 0.0)
    assert ax > 0 and abs(ay) < 1e-12  # nose down accelerates north
    ax, ay = thrust_acceleration_xy(10.0, 1.0, math.radians(10), 0.0, 0.0)
    assert ay > 0 and abs(ax) < 1e-12  # right wing down accelerates east


def test_super_twisting_drives_s_to_zero_with_disturbance():
    """STA altitude law on z'' = a_cmd + w(t): s -> 0 in finite time despite w."""
    law = SlidingModeAxis(2.5, 4.5, 0.5, 4.5, 0.0, 0.0)
    z, vz, dt, t = 0.5, 0.0, 0.001, 0.0
    w = lambda t: 0.8 + 0.5 * math.sin(2 * t)  # noqa: E731  |w'| = 1 < K2
    sig = []
    while t < 12.0:
        a = law.command(z, vz, 0.0, 0.0) + w(t)
        law.advance(dt, False)
        vz += a * dt
        z += vz * dt
        t += dt
        sig.append((t, abs(vz + 2.5 * z)))
    assert max(s for tt, s in sig if tt > 6.0) < 5e-3
    assert abs(z) < 5e-3


def test_tilt_mapping_directions_and_bound():
    m = 1.05
    roll, pitch, sat = tilt_limited_attitude(2.0, 0.0, 10.3, m, 0.0, math.sin(math.radians(40)))
    assert pitch < 0 and abs(roll) < 1e-12 and not sat  # accelerate north: nose down
    roll, pitch, sat = tilt_limited_attitude(0.0, 2.0, 10.3, m, 0.0, math.sin(math.radians(40)))
    assert roll > 0 and not sat  # accelerate east: right wing down
    # Yawed 90 deg, accelerating east is nose down.
    roll, pitch, sat = tilt_limited_attitude(0.0, 2.0, 10.3, m, math.pi / 2, math.sin(math.radians(40)))
    assert pitch < 0 and abs(roll) < 1e-9
    roll, pitch, sat = tilt_limited_attitude(30.0, -30.0, 10.3, m, 0.3, math.sin(math.radians(40)))
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert sat and tilt <= math.radians(40) + 1e-9


def test_thrust_mapping_inverts_and_applies_boost_once():
    mapping = ThrustMapping.from_hover_throttle(1.05, 0.49)
    for thrust in (2.0, 10.3, 18.0):
        for tilt in (0.0, 0.3, 0.6):
            v = mapping.to_normalized(thrust, tilt)
            assert 0.0 <= v <= 1.0
            assert abs(mapping.from_normalized(v, tilt) - thrust) < 1e-9
    # Hover at level: the value is the hover throttle; tilted, the value shrinks by cos.
    assert abs(mapping.to_normalized(1.05 * GRAVITY_M_S2, 0.0) - 0.49) < 1e-12
    assert abs(mapping.to_normalized(12.0, 0.5) - 12.0 * math.cos(0.5) / mapping.max_thrust_n) < 1e-12
    with pytest.raises(ValueError):
        ThrustMapping.from_hover_throttle(1.05, 1.2)


def test_thrust_scale_estimator_learns_stale_hover():
    """Reported hover 0.54, true 0.49: the produced thrust is 0.49/0.54 of the assumed."""
    est = ThrustScaleEstimator(1.05, time_constant_s=1.0, max_correction=0.4, max_accel_m_s2=3.0)
    true_ratio = 0.49 / 0.54
    vz, dt = 0.0, 0.02
    for i in range(600):
        nominal = 1.05 * GRAVITY_M_S2 / true_ratio * (1.0 + 0.05 * math.sin(0.5 * i * dt))
        est.update(vz, nominal, 0.05, -0.03, dt)
        # NED: vz' = g - k T cos / m
        vz += dt * (GRAVITY_M_S2 - true_ratio * nominal * math.cos(0.05) * math.cos(-0.03) / 1.05)
    assert abs(est.scale - true_ratio) < 0.01


def finite_floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(CONTROLLER_NAMES),
    pos=st.tuples(finite_floats(-1e6, 1e6), finite_floats(-1e6, 1e6), finite_floats(-1e4, 1e4)),
    vel=st.tuples(finite_floats(-1e3, 1e3), finite_floats(-1e3, 1e3), finite_floats(-1e3, 1e3)),
    att=st.tuples(finite_floats(-3.2, 3.2), finite_floats(-3.2, 3.2), finite_floats(-10, 10)),
    dt=finite_floats(-1.0, 5.0),
    steps=st.integers(1, 4),
)
def test_every_command_is_finite_and_inside_limits(name, pos, vel, att, dt, steps):
    ctl = make_controller(name, CFG)
    ref = Reference((0.0, 0.0, -2.0), (0.5, 0.0, 0.0), (0.0, 0.2, 0.0), 0.3)
    for k in range(steps):
        state = VehicleState(k * 0.02, pos, vel, *att)
        cmd = ctl.update(state, ref, dt)
        for v in (cmd.roll, cmd.pitch, cmd.yaw, cmd.thrust_n):
            assert math.isfinite(v)
        assert cmd.tilt <= CFG.limits.angle_max_rad + 1e-9
        assert CFG.limits.thrust_min_n <= cmd.thrust_n <= CFG.limits.thrust_max_n
        assert all(math.isfinite(f) for f in ctl.wind_force_estimate_n)


def test_non_finite_input_gives_level_hover_command():
    ctl = make_controller("sta-observer", CFG)
    bad = VehicleState(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), float("nan"), 0.0, 0.0)
    cmd = ctl.update(bad, Reference((0.0, 0.0, -2.0)), 0.02)
    assert cmd.roll == 0.0 and cmd.pitch == 0.0
    assert abs(cmd.thrust_n - 1.05 * GRAVITY_M_S2) < 1e-9


def test_unknown_controller_name():
    with pytest.raises(ValueError, match="unknown controller 'lqr'; known: sta-observer, sta, adaptive-sta, pid"):
        make_controller("lqr", CFG)


def test_the_controller_registry_is_what_the_config_accepts():
    """config.py validates controller.name against its own list and Literal: the registry
    must name the same controllers, in the same order (the CLI's choices)."""
    hints = typing.get_type_hints(type(CFG.controller))
    assert CONTROLLERS.names() == CONTROLLER_NAMES == typing.get_args(hints["name"])


def test_every_controller_is_three_laws():
    for name in CONTROLLERS:
        ctl = make_controller(name, CFG)
        assert all(isinstance(law, Law) for law in (ctl.x_law, ctl.y_law, ctl.z_law)), name


def test_a_registry_refuses_a_name_twice_and_keeps_the_order():
    reg: Registry[int] = Registry("widget")
    reg.register("b", 2)

    @reg.register("a")
    def one():
        return 1

    assert reg.names() == ("b", "a") and list(reg) == ["b", "a"] and "a" in reg and len(reg) == 2
    assert reg.get("a") is one and reg["b"] == 2
    with pytest.raises(ValueError, match="widget 'b' is already registered"):
        reg.register("b", 3)
    with pytest.raises(ValueError, match="unknown widget 'c'; known: b, a"):
        reg.get("c")


def test_only_observer_controllers_report_a_wind_estimate():
    state = VehicleState(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    for name in CONTROLLER_NAMES:
        ctl = make_controller(name, CFG)
        for k in range(100):  # vehicle accelerating east at 1 m/s^2 with level attitude
            s = VehicleState(k * 0.02, (0.0, 0.5 * (k * 0.02) ** 2, -2.0), (0.0, k * 0.02, 0.0), 0.0, 0.0, 0.0)
            ctl.update(s, Reference((0.0, 0.0, -2.0)), 0.02)
        fy = ctl.wind_force_estimate_n[1]
        if name in ("sta-observer", "pid-observer"):
            assert abs(fy - 1.05) < 0.1
        else:
            assert ctl.wind_force_estimate_n == (0.0, 0.0)
    assert state.is_finite()


class _Delegating:
    """A law that is not a built-in one (so the controller calls its methods, one by one)
    doing what a built-in law does."""

    def __init__(self, law):
        self.law = law

    @property
    def sigma(self):
        return self.law.sigma

    def reset(self):
        self.law.reset()

    def command(self, e_p, e_v, a_r, comp):
        return self.law.command(e_p, e_v, a_r, comp)

    def initialise(self, a_now, e_p, e_v, a_r, comp):
        self.law.initialise(a_now, e_p, e_v, a_r, comp)

    def advance(self, dt, frozen):
        self.law.advance(dt, frozen)


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_the_one_call_cycle_of_the_built_in_laws_is_the_cycle_through_their_methods(name):
    """The built-in laws are stepped by one kernel call (compiled where numba is); a law of
    one's own through its methods. The same laws both ways give the same commands, bit for
    bit, through saturation, gaps and repeated samples."""
    from stwind_companion.control.controllers import OuterLoopController

    def build(wrap):
        ref = make_controller(name, CFG)
        laws = [(_Delegating(law) if wrap else law) for law in (ref.x_law, ref.y_law, ref.z_law)]
        ctl = OuterLoopController(name, CFG, *laws, observer=ref.observer, use_observer=ref.use_observer)
        assert (ctl._tables is None) == wrap
        return ctl

    one_call, by_methods = build(False), build(True)
    rng = random.Random(7)
    start = VehicleState(0.0, (0.3, -0.2, -2.0), (0.1, 0.0, 0.0), 0.05, -0.03, 0.2)
    ref = Reference((0.0, 0.0, -2.0))
    for ctl in (one_call, by_methods):
        ctl.engage(start, ref, 10.0)
    t, saturated = 0.0, 0
    for k in range(600):
        dt = rng.choice((0.01, 0.01, 0.02, 0.0, 0.7))  # gaps and repeated samples too
        t += dt
        big = 3.0 if k % 50 < 5 else 0.3  # pushed into the tilt and thrust limits at times
        state = VehicleState(
            t,
            tuple(rng.gauss(0.0, big) for _ in "xyz"),
            tuple(rng.gauss(0.0, big) for _ in "xyz"),
            rng.gauss(0.0, 0.1),
            rng.gauss(0.0, 0.1),
            rng.gauss(0.0, 1.0),
        )
        ref_k = Reference((0.0, 0.0, -2.0), (0.5, 0.0, 0.0), (0.0, 0.2, 0.0), 0.3)
        a, b = one_call.update(state, ref_k, dt), by_methods.update(state, ref_k, dt)
        assert a == b, (k, a, b)
        saturated += a.diagnostics["tilt_saturated"] > 0.0
    assert saturated > 10
    assert one_call.wind_force_estimate_n == by_methods.wind_force_estimate_n
