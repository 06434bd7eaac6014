"""The fake firmware's flight-mode registry (sitl.autopilot.modes): one class per Copter
mode number, each with ArduCopter's per-mode answers (the ``Mode`` virtuals of
ArduCopter/mode.h and the mode_*.cpp overrides)."""

from __future__ import annotations

import math

from sitl.autopilot.modes import MODES, FlightMode, Mode, mode_from_number


def test_one_class_per_copter_mode_number():
    assert {int(m): m.name for m in Mode} == {
        0: "STABILIZE",
        2: "ALT_HOLD",
        4: "GUIDED",
        5: "LOITER",
        6: "RTL",
        9: "LAND",
        17: "BRAKE",
        20: "GUIDED_NOGPS",
    }
    assert set(MODES) == set(Mode) and len(set(MODES.values())) == len(Mode)
    for number, cls in MODES.items():
        assert issubclass(cls, FlightMode) and cls.number is number
    assert mode_from_number(4.0) is Mode.GUIDED
    assert mode_from_number(3) is None and mode_from_number(math.nan) is None and mode_from_number(math.inf) is None


def test_per_mode_answers_are_arducopters():
    # requires_GPS, allows_arming (GCS), position controller on the ground, in_guided_mode,
    # has_user_takeoff, needs home (ModeRTL::init)
    expected = {
        Mode.STABILIZE: (False, True, False, False, False, False),
        Mode.ALT_HOLD: (False, True, False, False, False, False),
        Mode.GUIDED: (True, True, True, True, True, False),
        Mode.LOITER: (True, True, True, False, False, False),
        Mode.RTL: (True, False, True, False, False, True),
        Mode.LAND: (False, False, True, False, False, False),
        Mode.BRAKE: (True, False, True, False, False, False),
        Mode.GUIDED_NOGPS: (False, True, False, True, True, False),
    }
    for mode, answers in expected.items():
        cls = MODES[mode]
        got = (
            cls.requires_position,
            cls.allows_arming,
            cls.uses_position_controller,
            cls.is_guided,
            cls.has_user_takeoff,
            cls.requires_home,
        )
        assert got == answers, mode.name
