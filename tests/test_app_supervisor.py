"""The supervisor's state machine on a fake vehicle with a point-mass plant."""

from __future__ import annotations

import math

import pytest
from app_fakes import DT, FakeVehicle, run

from stwind_companion.app.mission import load_mission
from stwind_companion.app.supervisor import FlightState, Supervisor
from stwind_companion.config import load_config
from stwind_companion.control import make_controller


def make(config, policy="on_guided", mission="hover", start_altitude_m=0.0, true_hover=0.36, **overrides):
    vehicle = FakeVehicle(config, true_hover=true_hover, start_altitude_m=start_altitude_m)
    sup = Supervisor(
        config,
        vehicle,
        make_controller("sta-observer", config),
        load_mission(config, mission),
        hover_throttle=0.39,
        autopilot_angle_max_rad=math.radians(45.0),
    )
    sup.policy = policy
    transitions = []
    sup.state_callbacks.append(lambda old, new, why: transitions.append(new))
    sup.start()
    return sup, vehicle, transitions


def pilot_takes_off_in_guided(sup, vehicle):
    """The pilot arms, climbs to 2 m under the autopilot, then selects GUIDED."""
    vehicle.armed = True
    vehicle.mode = 5
    vehicle.plant.position[2] = -2.0
    run(sup, vehicle, 1.0)
    assert sup.state is FlightState.WAITING_HEALTHY and not vehicle.setpoints
    vehicle.mode = 4
    run(sup, vehicle, 0.1, every_heartbeat=1)
    assert sup.state is FlightState.TRACKING


@pytest.fixture
def config():
    return load_config()


def in_limits(config, sp) -> bool:
    lim = config.limits
    values = (sp.roll, sp.pitch, sp.yaw, sp.thrust_n, sp.thrust_normalized, *sp.quaternion)
    return (
        all(math.isfinite(v) for v in values)
        and sp.tilt <= lim.angle_max_rad + 1e-9
        and lim.thrust_min_n <= sp.thrust_n <= lim.thrust_max_n
        and 0.0 <= sp.thrust_normalized <= 1.0
    )


def test_on_guided_engages_in_the_air_holds_and_learns_thrust_scale(config):
    sup, vehicle, transitions = make(config)
    run(sup, vehicle, 1.0)
    assert sup.state is FlightState.WAITING_HEALTHY  # disarmed on the ground: never engages
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 20.0)
    assert sup.state is FlightState.TRACKING
    err = [math.hypot(*e) for e in sup.record.error_xy_m[-250:]]
    assert max(err) < 0.01
    assert abs(vehicle.plant.position[2] + 2.0) < 0.02
    # reported hover 0.39 vs true 0.36: the learned scale restores the true thrust (docs/method.md#thrust-mapping)
    assert sup.thrust.scale == pytest.approx(0.39 / 0.36, rel=0.01)
    assert all(in_limits(config, sp) for _, sp in vehicle.setpoints)
    assert {name for name, _ in vehicle.named} == {"WIND_FX", "WIND_FY", "WIND_ALRM"}
    assert ("INFO", "STW TRACKING: pilot selected GUIDED in the air; flying hover (30 s)") in vehicle.texts


def test_wind_estimate_within_5_percent_despite_stale_hover(config):
    sup, vehicle, _ = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    vehicle.plant.wind_n = (1.0, 4.0)
    run(sup, vehicle, 15.0)
    fx, fy = sup.monitor.force_n
    assert math.hypot(fx - 1.0, fy - 4.0) < 0.05 * math.hypot(1.0, 4.0)
    cfx, cfy = sup.ctl.wind_force_estimate_n
    assert math.hypot(cfx - 1.0, cfy - 4.0) < 0.05 * math.hypot(1.0, 4.0)


def test_pilot_override_stops_setpoints_at_once_and_reengages_on_guided(config):
    sup, vehicle, transitions = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 3.0)
    vehicle.mode = 5  # pilot selects LOITER
    vehicle.heartbeat()
    sup.step(None)
    t_switch = vehicle.t
    assert sup.state is FlightState.YIELDED
    run(sup, vehicle, 5.0)
    assert not [t for t, _ in vehicle.setpoints if t > t_switch]
    assert not [m for t, m, _ in vehicle.mode_requests if t >= t_switch]
    vehicle.mode = 4
    run(sup, vehicle, 2.0, every_heartbeat=1)
    assert transitions[-2:] == [FlightState.YIELDED, FlightState.TRACKING]
    assert [t for t, _ in vehicle.setpoints if t > t_switch + 5.0]


def test_auto_engage_retries_arming_then_takes_off_and_lands_at_mission_end(config):
    sup, vehicle, transitions = make(config, policy="auto")
    vehicle.arm_refusals = 2
    steps = run(sup, vehicle, 60.0, until=lambda: sup.done)
    assert sup.done and sup.outcome.ok and sup.outcome.landed_disarmed, sup.outcome
    assert transitions == [
        FlightState.WAITING_HEALTHY,
        FlightState.ENGAGING,
        FlightState.TAKEOFF,
        FlightState.TRACKING,
        FlightState.LANDING,
        FlightState.DONE,
    ]
    assert [m for _, m, _ in vehicle.mode_requests] == [4, 9]
    assert sup.outcome.touchdown_time_s is not None
    # the mission flew at 2 m above the take-off point for its 30 s
    assert sup.record.mission_time_s[-1] == pytest.approx(30.0, abs=0.05)
    assert max(math.hypot(*e) for e in sup.record.error_xy_m) < 0.05
    assert steps * DT < 60.0


def test_land_not_confirmed_is_escalated_and_retried_while_holding(config):
    sup, vehicle, _ = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    vehicle.refuse_modes = {9}
    sup.request_landing("test")
    assert sup.state is FlightState.LANDING
    n0 = len(vehicle.setpoints)
    run(sup, vehicle, 3.5)
    critical = [t for sev, t in vehicle.texts if sev == "CRITICAL" and "LAND NOT CONFIRMED" in t]
    assert len(critical) >= 3 and sup.outcome.land_request_failures >= 3
    assert len(vehicle.setpoints) - n0 > 150  # still holding in GUIDED
    assert abs(vehicle.plant.position[2] + 2.0) < 0.05
    vehicle.refuse_modes = set()
    run(sup, vehicle, 10.0, until=lambda: sup.done)
    assert sup.done and sup.outcome.landed_disarmed


def test_landed_still_armed_is_reported_and_disarm_only_if_configured(config):
    sup, vehicle, _ = make(config)
    vehicle.autopilot_disarms_on_touchdown = False
    pilot_takes_off_in_guided(sup, vehicle)
    sup.request_landing("test")
    run(sup, vehicle, 20.0, until=lambda: sup.done)
    assert sup.done and sup.outcome.ok and sup.outcome.landed_still_armed and not sup.outcome.landed_disarmed
    assert vehicle.armed  # not disarmed by the companion
    assert any(sev == "CRITICAL" and t.startswith("landed, still armed") for sev, t in vehicle.texts)
    cfg = load_config(overrides={"supervisor": {"disarm_on_touchdown": True}})
    sup, vehicle, _ = make(cfg)
    vehicle.autopilot_disarms_on_touchdown = False
    pilot_takes_off_in_guided(sup, vehicle)
    sup.request_landing("test")
    run(sup, vehicle, 20.0, until=lambda: sup.done)
    assert sup.done and not vehicle.armed and sup.outcome.landed_disarmed


def test_link_loss_short_resumes_long_lands(config):
    for cut_s, expect in ((1.0, FlightState.TRACKING), (5.0, FlightState.LANDING)):
        sup, vehicle, transitions = make(config)
        pilot_takes_off_in_guided(sup, vehicle)
        run(sup, vehicle, 3.0)
        n0 = len(vehicle.setpoints)
        # no telemetry: the vehicle flies on, the companion's clock advances
        steps = int(cut_s / DT)
        for _ in range(steps):
            vehicle.plant.step(vehicle.mode, vehicle.armed)
            vehicle.t += DT
            sup.step(None)
        assert sup.state is FlightState.LINK_LOST and len(vehicle.setpoints) == n0
        assert not [m for t, m, _ in vehicle.mode_requests if t > vehicle.t - cut_s]  # nothing while down
        run(sup, vehicle, 1.0)
        assert sup.state is expect, transitions
        assert sup.outcome.link_losses and sup.outcome.link_losses[0][1] == pytest.approx(cut_s + DT, abs=0.03)


def test_wind_alarm_lands_with_critical_text_naming_the_force(config):
    sup, vehicle, _ = make(config, mission="hover")
    pilot_takes_off_in_guided(sup, vehicle)
    t0 = vehicle.t
    for _ in range(int(30 / DT)):
        vehicle.plant.wind_n = (0.0, min(8.0, 8.0 * (vehicle.t - t0) / 20.0))
        run(sup, vehicle, DT)
        if sup.state is not FlightState.TRACKING:
            break
    assert sup.state is FlightState.LANDING and sup.outcome.alarm_time_s is not None
    level = sup.alarm.alarm_force_n
    assert level == pytest.approx(6.5, abs=1e-4)  # the paper vehicle's level: 0.631253 of m g tan(45 deg)
    crossing = t0 + 20.0 * level / 8.0
    assert 0.0 < sup.outcome.alarm_time_s - crossing <= config.alarm.alarm_hold_s + 1.0
    warn = [t for sev, t in vehicle.texts if sev == "WARNING" and t.startswith("Wind warning")]
    alarm = [t for sev, t in vehicle.texts if sev == "CRITICAL" and t.startswith("WIND ALARM")]
    assert len(warn) == 1 and len(alarm) == 1 and " N" in alarm[0]
    assert float(alarm[0].split("force ")[1].split(" N")[0]) > level
    assert vehicle.mode_requests[-1][1] == 9


def test_bad_telemetry_never_produces_a_command_outside_limits(config):
    sup, vehicle, _ = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 2.0)
    n0 = len(vehicle.setpoints)
    run(sup, vehicle, 0.5, attitude_override=(math.nan, 0.0, 0.0))
    assert len(vehicle.setpoints) - n0 <= 5  # only while the last good attitude is < 0.1 s old
    run(sup, vehicle, 0.1, position_offset=(100.0, 0.0, 0.0))  # a 100 m glitch, shorter than a reset
    run(sup, vehicle, 2.0)
    run(sup, vehicle, 3.0, position_offset=(100.0, 0.0, 0.0))  # a persistent jump: EKF reset
    assert sup.state is FlightState.TRACKING
    assert all(in_limits(config, sp) for _, sp in vehicle.setpoints)
    assert vehicle.decoder.rejected["attitude not finite"] >= 20 and vehicle.decoder.rejected["position jump"] >= 5
    # after the reset the reference moved with the telemetry: the vehicle stays put
    assert abs(vehicle.plant.position[0]) < 0.05


def test_alarm_level_above_75_percent_of_land_capacity_is_warned():
    # fixed levels in N (the default levels are fractions of this capacity: never above it)
    config = load_config(overrides={"alarm": {"warn_force_n": 5.5, "alarm_force_n": 6.5}})
    vehicle = FakeVehicle(config)
    Supervisor(
        config,
        vehicle,
        make_controller("sta", config),
        load_mission(config, "hover"),
        hover_throttle=0.39,
        autopilot_angle_max_rad=math.radians(30.0),
    )
    # m g tan 30 deg = 5.9 N: the 6.5 N alarm would hand LAND a wind it cannot hold (docs/method.md#wind-alarm)
    assert [t for sev, t in vehicle.texts if sev == "WARNING"] == [
        "wind alarm 6.5 N above 75% of the LAND capacity 5.9 N (ANGLE_MAX 30 deg)"
    ]
    quiet = FakeVehicle(config)
    Supervisor(
        config,
        quiet,
        make_controller("sta", config),
        load_mission(config, "hover"),
        hover_throttle=0.39,
        autopilot_angle_max_rad=math.radians(45.0),
    )
    assert quiet.texts == []


def test_pilot_override_while_land_is_pending_cancels_the_request(config):
    sup, vehicle, _ = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    vehicle.slow_modes = {9}
    sup.request_landing("test")
    land_tx = vehicle.pending_tx[-1]
    run(sup, vehicle, 0.5)
    assert sup.state is FlightState.LANDING and land_tx.pending
    vehicle.mode = 5  # the pilot takes over before LAND took
    vehicle.heartbeat()
    sup.step(None)
    assert sup.state is FlightState.YIELDED
    assert not land_tx.pending and "cancelled (pilot selected LOITER)" in land_tx.error


def test_position_lost_with_heartbeats_follows_the_autopilots_land(config):
    sup, vehicle, transitions = make(config)
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 2.0)
    n0 = len(vehicle.setpoints)
    for k in range(int(3.0 / DT)):  # the EKF loses position: no LOCAL_POSITION_NED, heartbeats go on
        vehicle.plant.step(vehicle.mode, vehicle.armed)
        vehicle.t += DT
        if k == 60:
            vehicle.mode = 9  # ArduCopter's EKF failsafe lands
        if k % 50 == 0 or k == 60:
            vehicle.heartbeat()
        sup.step(None)
    assert transitions[-2:] == [FlightState.LINK_LOST, FlightState.LANDING] and len(vehicle.setpoints) == n0
    assert not vehicle.mode_requests[1:]  # the companion requested nothing
    run(sup, vehicle, 10.0, until=lambda: sup.done)
    assert sup.done and sup.outcome.ok and sup.outcome.landed_disarmed


def test_watchdog_brake_during_a_link_loss_lands_and_a_pilots_brake_is_yielded_to(config):
    """With the companion watchdog on the autopilot (STW_WD_MODE 17): BRAKE showing when the
    link comes back is the watchdog's, and the companion lands; BRAKE selected while its
    setpoints flow is a pilot's, and it yields (docs/arducopter.md#companion-watchdog)."""
    sup, vehicle, transitions = make(config)
    sup.watchdog_mode = 17
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 3.0)
    for _ in range(int(1.0 / DT)):  # no telemetry for 1 s: the watchdog brakes meanwhile
        vehicle.plant.step(vehicle.mode, vehicle.armed)
        vehicle.t += DT
        sup.step(None)
    assert sup.state is FlightState.LINK_LOST
    vehicle.mode = 17
    run(sup, vehicle, 1.0, every_heartbeat=1)
    assert sup.state is FlightState.LANDING, sup.outcome.transitions[-3:]
    assert any(new == "LANDING" and "watchdog switched to BRAKE" in why for _, _, new, why in sup.outcome.transitions)
    assert [m for _, m, _ in vehicle.mode_requests][-1:] == [9]

    sup, vehicle, transitions = make(config)
    sup.watchdog_mode = 17
    pilot_takes_off_in_guided(sup, vehicle)
    run(sup, vehicle, 3.0)
    vehicle.mode = 17  # the pilot selects BRAKE
    vehicle.heartbeat()
    sup.step(None)
    assert sup.state is FlightState.YIELDED
    run(sup, vehicle, 2.0)
    assert not [m for t, m, _ in vehicle.mode_requests if m == 9]
