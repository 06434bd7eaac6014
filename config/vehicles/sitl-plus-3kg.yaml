# ArduPilot SITL's default multicopter ("--model +", the frame the real-firmware tests fly)
# as a plant for the fake autopilot:
#
#     stwind-sitl --config config/vehicles/sitl-plus-3kg.yaml --connect ...
#     stwind-companion sim --vehicle sitl-plus-3kg ...     (companion: vehicle.mass_kg 3.0)
#
# A simulator config (sitl.config), layered on sitl/defaults.yaml. Sources: libraries/SITL/SIM_Frame.h/.cpp (default_model,
# Frame::init), SIM_Motor.cpp (Motor::setup_params, calculate_forces, calc_thrust) at the
# ArduPilot commit of the prebuilt binary, and figures measured on that binary.
# The companion's own config for this vehicle is separate, and only its mass:
#     vehicle: {mass_kg: 3.0}
# this file is the truth the fake flies, not what the companion knows.

vehicle:
  mass_kg: 3.0                      # SIM_Frame default_model.mass
  # Motor::setup_params puts each motor at diagonal_size (0.35 m) from the centre, on the
  # +/x arms of quad_plus_motors (90, -90, 0, 180 deg).
  arm_length_m: 0.35
  # Frame::init with no inertia given: 50 % of the mass on a ring of radius diagonal/2,
  # Ixx = Iyy = m 0.25 (d/2)^2, Izz = m 0.5 (d/2)^2 with d = 0.35 m.
  inertia_kg_m2: [0.02297, 0.02297, 0.04594]
  thrust_coefficient_n_s2: 2.1e-5   # Kf (only Kf w_max^2 matters: it sets T_max below)
  # SIM_Motor: yaw torque = 0.05 diagonal_size thrust x command; at hover (command ~0.55)
  # that is 0.0096 m of torque per N of thrust: Kt = 0.0096 Kf.
  torque_coefficient_n_m_s2: 2.0e-7
  # T_max = 4 Kf w_max^2 = 80.4 N: the true hover throttle W / T_max = 0.366, the
  # throttle the real firmware hovers this frame at (CTUN.ThO 0.366 calm, 0.369 in 5 m/s;
  # MOT_THST_HOVER still reads 0.39 = hoverThrOut until it is learned).
  max_rotor_speed_rad_s: 978.0
  min_rotor_speed_rad_s: 0.0        # MOT_SPIN_MIN idle is the autopilot's (sitl.autopilot.motors)
  # SIM_Motor has no motor lag, only a command slew limit (slew_max 150 %/s); a short
  # first-order lag stands in for it.
  motor_time_constant_s: 0.02
  rotor_inertia_kg_m2: 0.0
  frame: plus

sim:
  thrust_expo: 0.65                 # default_model.propExpo (= MOT_THST_EXPO: linear thrust)
  attitude:
    # ArduCopter's own defaults: they are tuned for this very frame (0.5 F_max 2 arm / Ixx
    # = 306 rad/s^2 of roll acceleration per unit output).
    rate_p: 0.135                   # ATC_RAT_RLL/PIT_P
    rate_i: 0.135                   # ATC_RAT_RLL/PIT_I
    rate_d: 0.0036                  # ATC_RAT_RLL/PIT_D
    yaw_rate_p: 0.18                # ATC_RAT_YAW_P
    yaw_rate_i: 0.018               # ATC_RAT_YAW_I
    yaw_rate_filter_hz: 2.5         # ATC_RAT_YAW_FLTE
    yaw_accel_max_deg_s2: 270.0     # ATC_ACCEL_Y_MAX 27000 cdeg/s^2
  drag:
    # SITL's drag: per-motor momentum drag, linear in the body-frame air velocity
    # (SIM_Motor.cpp), plus the body's areaCd drag, quadratic (SIM_Frame.cpp, sized so that
    # refSpd 15.08 m/s holds refAngle 45 deg). Fitted to the real binary's hover tilt in
    # SIM_WIND_SPD (SIM_WIND_T 1): 5 m/s -> 11.6 deg, 9.2 m/s -> 26.1 deg, i.e.
    # m g tan(tilt) = 6.04 N and 14.41 N; F = (c1 + c2 v) v through both points.
    linear_n_per_m_s: 0.781
    quadratic_n_per_m2_s2: 0.0854

autopilot:
  angle_max_deg: 30.0               # ANGLE_MAX 3000 (ArduCopter's default, as the real SITL boots)
  mot_thst_hover: 0.39              # MOT_THST_HOVER as the real SITL reports it at boot
  mot_hover_learn: 2                # MOT_HOVER_LEARN 2: learned in flight, as on the real SITL

