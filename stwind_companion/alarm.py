"""Threshold wind alarm on the estimated horizontal wind force (docs/method.md#wind-alarm).

Pure logic on (time, |F_hat_xy|) samples, so the companion app, the in-process
simulator and ``replay`` share it. Two levels, each with a hold time: the level must be
exceeded continuously for ``hold_s`` before it fires. A warning fires once per episode;
an episode ends when the force falls below ``HYSTERESIS`` x the warning level. The alarm
latches: once the vehicle is told to land, the wind dropping for a moment does not
un-land it.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass

log = logging.getLogger(__name__)

HYSTERESIS = 0.9
"""A warning episode ends below 90 % of the warning level (no flapping on noise)."""
ANGLE_MAX_UNREAD_DEG = 30.0
"""ANGLE_MAX assumed when the autopilot did not report it: ArduCopter's default, and
the lower the angle the lower (the safer) capacity-relative levels are."""


class AlarmLevel(enum.IntEnum):
    NONE = 0
    WARNING = 1
    ALARM = 2


@dataclass(frozen=True)
class AlarmEvent:
    time_s: float
    level: AlarmLevel
    force_n: float

    def message(self) -> str:
        if self.level is AlarmLevel.ALARM:
            return f"WIND ALARM: est. wind force {self.force_n:.1f} N, landing"
        return f"Wind warning: est. wind force {self.force_n:.1f} N"


class WindAlarm:
    """Warning and alarm levels with hold times on |F_hat_xy| (N)."""

    def __init__(self, warn_force_n: float, warn_hold_s: float, alarm_force_n: float, alarm_hold_s: float):
        self.warn_force_n, self.warn_hold_s = warn_force_n, warn_hold_s
        self.alarm_force_n, self.alarm_hold_s = alarm_force_n, alarm_hold_s
        self.reset()

    @classmethod
    def from_config(cls, config, autopilot_angle_max_rad: float | None) -> WindAlarm:
        """Levels for ``config.vehicle`` under an autopilot whose LAND leans up to
        ``autopilot_angle_max_rad`` (ANGLE_MAX as read on connect; None: not read)."""
        a = config.alarm
        if autopilot_angle_max_rad is None:
            autopilot_angle_max_rad = math.radians(ANGLE_MAX_UNREAD_DEG)
            if a.relative:
                log.warning("autopilot ANGLE_MAX unknown: wind-alarm levels set for %g deg", ANGLE_MAX_UNREAD_DEG)
        warn, alarm = a.levels_n(config.vehicle.mass_kg, autopilot_angle_max_rad)
        return cls(warn, a.warn_hold_s, alarm, a.alarm_hold_s)

    def reset(self) -> None:
        self.level = AlarmLevel.NONE
        self.warning_episodes = 0
        self.alarm_time_s: float | None = None
        self._warn_since: float | None = None
        self._alarm_since: float | None = None
        self._in_warning_episode = False

    @property
    def alarmed(self) -> bool:
        return self.alarm_time_s is not None

    def update(self, time_s: float, force_xy_n: tuple[float, float]) -> AlarmEvent | None:
        """Feed one estimate; returns the event that fired at this sample, if any."""
        force = math.hypot(*force_xy_n)
        if not math.isfinite(force):
            return None  # a bad sample neither raises nor clears anything
        event = None
        if force > self.alarm_force_n:
            self._alarm_since = time_s if self._alarm_since is None else self._alarm_since
            if not self.alarmed and time_s - self._alarm_since >= self.alarm_hold_s:
                self.alarm_time_s = time_s
                self.level = AlarmLevel.ALARM
                event = AlarmEvent(time_s, AlarmLevel.ALARM, force)
        else:
            self._alarm_since = None
        if force > self.warn_force_n:
            self._warn_since = time_s if self._warn_since is None else self._warn_since
            if not self._in_warning_episode and time_s - self._warn_since >= self.warn_hold_s:
                self._in_warning_episode = True
                self.warning_episodes += 1
                if self.level is AlarmLevel.NONE:
                    self.level = AlarmLevel.WARNING
                event = event or AlarmEvent(time_s, AlarmLevel.WARNING, force)
        else:
            self._warn_since = None
            if force < HYSTERESIS * self.warn_force_n:
                self._in_warning_episode = False
                if self.level is AlarmLevel.WARNING:
                    self.level = AlarmLevel.NONE
        return event
