"""The companion's watchdog on the autopilot, flown the same way on the fake and the real
ArduCopter (docs/arducopter.md#companion-watchdog).

Without it a link loss leaves the vehicle flying the last setpoint for GUID_TIMEOUT, then
level with zero climb rate: it coasts at its speed and the wind blows it away (7.6 m in
a 5 s cut in a 5 m/s wind with GUID_TIMEOUT 0.5). With ``stwind_watchdog.lua`` installed
(SCR_ENABLE 1) the autopilot switches to BRAKE STW_WD_TMO (0.3 s) after the last setpoint
and holds the position; when the link is back the companion, which knows the watchdog's
mode from STW_WD_MODE, lands. The circle in a 5 m/s wind through the relay, the link cut
for 5 s 15 s into the circle; every figure in vehicle time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from both_autopilots import AUTOPILOTS, autopilot
from mavlink_relay import MavlinkRelay
from pacing import paced
from pymavlink import mavutil
from real_sitl_harness import COMPANION_3KG, ground_station, start_companion, write_config
from real_sitl_watch import (
    ALARM_3KG,
    EARTH_RADIUS_M,
    MODE_GUIDED,
    MODE_LAND,
    WIND_M_S,
    Watch,
    assert_setpoints_within_limits,
)

from stwind_companion.copter_modes import CopterMode

mavlink = mavutil.mavlink
SPEEDUP = paced(4.0)
"""As the latency tests: a stall of a busy host must not look like the cut."""
MODE_BRAKE = CopterMode.BRAKE
CUT_S = 5.0
WATCHDOG_TMO_S = 0.3
"""STW_WD_TMO's default in the script."""


def moved_m(a, b) -> float:
    """Horizontal distance between two GLOBAL_POSITION_INT fixes (m)."""
    north = math.radians((b.lat - a.lat) * 1e-7) * EARTH_RADIUS_M
    east = math.radians((b.lon - a.lon) * 1e-7) * EARTH_RADIUS_M * math.cos(math.radians(a.lat * 1e-7))
    return math.hypot(north, east)


@pytest.mark.parametrize("kind", AUTOPILOTS)
def test_watchdog_brakes_a_5s_link_cut_and_the_companion_lands(kind, request, tmp_path):
    config = write_config(tmp_path, COMPANION_3KG, ALARM_3KG)
    with (
        autopilot(kind, request, tmp_path, WIND_M_S, SPEEDUP, watchdog=True) as ap,
        MavlinkRelay(("127.0.0.1", ap.port(0))) as relay,
    ):
        run = start_companion(tmp_path, relay.url, config, "--engage", "auto", "--mission", "circle", speedup=SPEEDUP)
        try:
            watch = Watch(ground_station(ap, serial=1), run)
            watch.stream(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
            watch.until(lambda t, m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 1900)
            assert watch.gcs.param("STW_WD_TMO") == pytest.approx(WATCHDOG_TMO_S)  # the script is running
            cut = relay.pause(CUT_S, start_s=watch.t + 15.0)
            watch.until(lambda t, m: cut.done.is_set() and t >= cut.ended_s + 3.0)
            assert run.wait(timeout_s=120.0) == 0, run.output[-2000:]
        finally:
            run.kill()
    assert relay.error is None, relay.error
    beats = [(t, m.custom_mode) for t, m in watch.heard if m.get_type() == "HEARTBEAT"]
    braked = [t for t, mode in beats if mode == MODE_BRAKE]
    assert braked, beats[-20:]
    # BRAKE the watchdog's timeout after the last setpoint (the one before the cut, at
    # most a period early), seen within a heartbeat period (1 Hz); a HEARTBEAT carries
    # no time: the watch dates it by the newest GLOBAL_POSITION_INT (10 Hz), up to a
    # period before it was sent (0.195 s after the cut began, once, on the real firmware)
    assert cut.began_s + WATCHDOG_TMO_S - 0.05 - 0.1 <= braked[0] <= cut.began_s + WATCHDOG_TMO_S + 1.1, (
        cut.began_s,
        braked[0],
    )
    assert all(mode == MODE_GUIDED for t, mode in beats if cut.began_s - 3.0 <= t < cut.began_s)
    fixes = watch.series("GLOBAL_POSITION_INT", cut.began_s - 0.1, cut.ended_s + 0.1)
    drift = max(moved_m(fixes[0], fix) for fix in fixes)
    print(f"\n{kind}: BRAKE {braked[0] - cut.began_s:.2f} s into the cut, drift over the {CUT_S:g} s cut {drift:.2f} m")
    assert drift < 2.0, drift
    landed = [t for t, mode in beats if mode == MODE_LAND]
    # a HEARTBEAT carries no time: the watch dates it by the newest GLOBAL_POSITION_INT
    # (10 Hz), up to a period before it was sent
    assert landed and cut.ended_s - 0.1 <= landed[0] <= cut.ended_s + 3.0, (cut.ended_s, landed[:1])
    texts = [e["text"] for e in run.events()]
    assert any(t.startswith("companion watchdog on the autopilot: mode 17") for t in texts), texts
    assert run.summary["outcome"].startswith("landed"), run.summary
    c = run.cycles()
    assert assert_setpoints_within_limits(c, config) > 500
    thrust = c["cmd_thrust_n"][c["commanding"] == 1]
    assert np.ptp(thrust) < 15.0, (thrust.min(), thrust.max())  # no swing towards either limit
