"""The mission as flown and the bumpless engagement onto it (docs/method.md#engagement).

:class:`FlownMission` holds the mission's trajectory from the engagement's origin, the
:class:`~stwind_companion.trajectory.Join` that starts it from the vehicle's state, the
vehicle time it started, and the EKF position resets since (the reference moves with the
telemetry, so a reset does not move the vehicle), and restarts the controller where the
vehicle is. It outlives TRACKING: a link loss rejoins it, and ``mission_start_s`` /
``reference_trajectory`` read it after the flight.
"""

from __future__ import annotations

from stwind_companion.control import thrust_acceleration_xy
from stwind_companion.control.types import Reference, Vec3
from stwind_companion.trajectory import Join


class FlownMission:
    def __init__(self, config, mission, controller, estimates):
        self.mission = mission
        self.ctl = controller
        self.estimates = estimates
        self.engagement = config.controller.engagement
        self.mission_traj = None
        """The mission itself, from the engagement's origin (mission time)."""
        self.traj = None
        """The mission as flown: joined from the vehicle's state (mission time, before any shift)."""
        self.t0_s = 0.0
        """Vehicle time (s since boot) the mission started."""
        self.shift_ned: Vec3 = (0.0, 0.0, 0.0)
        """Accumulated EKF position resets (m, NED) since the engagement."""

    @property
    def duration_s(self) -> float:
        return self.traj.duration_s

    def start(self, origin_ned, yaw: float, t0_s: float) -> None:
        """A new engagement: the mission from ``origin_ned`` with heading ``yaw`` (rad), at ``t0_s``."""
        self.mission_traj = self.mission.trajectory(tuple(origin_ned), yaw)
        self.shift_ned = (0.0, 0.0, 0.0)
        self.t0_s = t0_s

    def join(self, sample, t_mission_s: float) -> None:
        """Bumpless (re-)engagement: the reference restarts at the vehicle's position,
        velocity and acceleration and joins the mission at ``t_mission_s``; the controller
        restarts at the attitude and thrust being flown."""
        state = sample.state
        thrust, disturbance = self.estimates.vehicle_effort(state, self.ctl.mass_kg)
        a_thr = thrust_acceleration_xy(thrust, self.ctl.mass_kg, state.roll, state.pitch, state.yaw)
        accel = (a_thr[0] + disturbance[0], a_thr[1] + disturbance[1], 0.0)
        start = Reference(
            tuple(p - d for p, d in zip(state.position_ned, self.shift_ned)), tuple(state.velocity_ned), accel
        )  # type: ignore[arg-type]
        eng = self.engagement
        self.traj = Join(self.mission_traj, start, t_mission_s, eng.accel_max_m_s2, eng.jerk_max_m_s3)
        self.ctl.engage(state, self.reference(t_mission_s), thrust, disturbance)

    def restart_controller(self, sample, ref: Reference) -> None:
        """The controller from the vehicle's state towards ``ref`` (the reference unchanged)."""
        thrust, disturbance = self.estimates.vehicle_effort(sample.state, self.ctl.mass_kg)
        self.ctl.engage(sample.state, ref, thrust, disturbance)

    def shift(self, reset_ned) -> None:
        """An EKF position reset of ``reset_ned`` (m): the reference moves with it."""
        self.shift_ned = tuple(a + b for a, b in zip(self.shift_ned, reset_ned))  # type: ignore[assignment]

    def reference(self, t_mission_s: float) -> Reference:
        """The reference at mission time ``t_mission_s``, shifted by the EKF resets."""
        ref = self.traj.reference(t_mission_s)
        if not any(self.shift_ned):
            return ref
        p = tuple(a + b for a, b in zip(ref.position_ned, self.shift_ned))
        return Reference(p, ref.velocity_ned, ref.acceleration_ned, ref.yaw)  # type: ignore[arg-type]
