# stwind-sitl default configuration: the simulator's plant and its fake ArduCopter.
#
# Owned by the simulator (sitl.config), not the companion: nothing here ships to a
# drone. Every key must be here; a user file (stwind-sitl --config FILE,
# stwind-companion sim|demo --sitl-config FILE, or a preset of config/vehicles/)
# overrides any subset. The plant is the paper's quadrotor; the fake firmware boots with
# ArduCopter 4.7's parameter defaults (ANGLE_MAX 30 deg, MOT_THST_HOVER 0.35 learned in
# flight). Units: SI; keys ending in _deg are degrees. Frames: NED world, FRD body.

vehicle:                            # the airframe as it truly is (docs/method.md#plant)
  # Paper Table I (Hamadi et al., ICUAS 2019) unless said otherwise.
  mass_kg: 1.05                     # kg
  arm_length_m: 0.21                # m, centre to rotor axis
  inertia_kg_m2: [3.47e-2, 3.47e-2, 5.31e-2]   # kg m^2, Ixx Iyy Izz (FRD principal axes)
  thrust_coefficient_n_s2: 2.1e-5   # Kf, N s^2/rad^2: rotor thrust F = Kf w^2
  torque_coefficient_n_m_s2: 4.0e-7 # Kt, N m s^2/rad^2: reaction torque tau = Kt w^2
  # The paper gives no w_max. 500 rad/s gives T_max = 4 Kf w_max^2 = 21.0 N, a
  # thrust-to-weight ratio of 2.04 (docs/method.md#plant asks for ~2); true hover throttle = 0.49.
  max_rotor_speed_rad_s: 500.0      # rad/s
  min_rotor_speed_rad_s: 0.0        # rad/s (motor floor; 0 = may stop)
  motor_time_constant_s: 0.03       # s, first-order motor lag (20-50 ms)
  rotor_inertia_kg_m2: 0.0          # Jr, kg m^2; 0 turns the gyroscopic term off
  frame: plus                       # plus (paper Fig. 1) or x


sim:                                # the simulated plant (sitl), docs/method.md#plant
  physics_rate_hz: 400.0            # Hz, fixed-step RK4
  telemetry_rate_hz: 50.0           # Hz, state-estimate samples (LOCAL_POSITION_NED rate)
  inner_loop: ardupilot             # ardupilot (default) | paper-sta
  thrust_expo: 0.65                 # MOT_THST_EXPO of the simulated ESC/motor curve

  attitude:                         # ArduCopter AC_AttitudeControl (docs/arducopter.md#attitude-and-position-controllers), sitl.plant.inner_loop
    # Shaping and angle loop: ArduCopter's defaults. The rate loops' outputs are normalised
    # mixer units (1 = full differential authority), so their gains depend on the
    # airframe: ArduCopter's defaults suit its default 3 kg SITL frame (~200 rad/s^2 of
    # roll acceleration per unit output); this vehicle has 0.5 F_max sum|lever| / Ixx =
    # 31.8 rad/s^2 per unit, so the roll/pitch rate gains are the defaults x 6.4, which
    # keeps the rate-loop crossover at ~27 rad/s. Measured: a 10 deg pitch step reaches
    # 90 % in 0.31 s with 1.3 % overshoot (real ArduCopter: ~0.37 s; tests/test_plant_inner_loop.py).
    input_tc_s: 0.15                # s, ATC_INPUT_TC
    angle_p: 4.5                    # 1/s, ATC_ANG_RLL/PIT_P
    yaw_angle_p: 4.5                # 1/s, ATC_ANG_YAW_P
    accel_max_deg_s2: 1100.0        # deg/s^2, ATC_ACCEL_R/P_MAX 110000 cdeg/s^2
    # Yaw: this vehicle's yaw authority is weak (Kt/Kf = 0.019 m: 3.8 rad/s^2 = 216 deg/s^2
    # per unit output), below ArduCopter's 270 deg/s^2 default, which then overshoots a
    # 10 deg yaw step by ~45 %. 120 deg/s^2 stays inside the authority, and rate P 5 with a
    # 10 Hz error filter (default 2.5 Hz adds 64 ms of lag) keep the overshoot to ~2 %.
    yaw_accel_max_deg_s2: 120.0     # deg/s^2 (ATC_ACCEL_Y_MAX default 27000 cdeg/s^2)
    rate_p: 0.86                    # per rad/s, ATC_RAT_RLL/PIT_P (default 0.135, x 6.4)
    rate_i: 0.86                    # per rad, ATC_RAT_RLL/PIT_I (default 0.135, x 6.4)
    rate_d: 0.023                   # per rad/s^2, ATC_RAT_RLL/PIT_D (default 0.0036, x 6.4)
    rate_imax: 0.5                  # ATC_RAT_RLL/PIT_IMAX
    rate_filter_hz: 20.0            # Hz, ATC_RAT_*_FLTT/FLTD (target and derivative filters)
    yaw_rate_p: 5.0                 # per rad/s, ATC_RAT_YAW_P (default 0.18, see above)
    yaw_rate_i: 0.5                 # per rad, ATC_RAT_YAW_I (default 0.018; kept at P/10)
    yaw_rate_imax: 0.5              # ATC_RAT_YAW_IMAX
    yaw_rate_filter_hz: 10.0        # Hz, ATC_RAT_YAW_FLTE (default 2.5, see above)
    rate_max_deg_s: 720.0           # deg/s, cap on the target body rate

  paper_attitude:                   # paper eqs. 30, 37, Table II (option inner_loop: paper-sta)
    lambda_rp: 3.5
    k1_rp: 4.5
    k2_rp: 4.5
    lambda_yaw: 2.1
    k1_yaw: 5.0
    k2_yaw: 3.5
    sat_eps_rad_s: 0.05             # rad/s, sat(s/eps) in place of sgn (paper eq. 54)

  drag:                             # wind as air velocity -> force (docs/method.md#plant)
    # F = -(c1 + c2 |v_air|) v_air. 0.3 N/(m/s) is the rotor momentum drag of a ~1 kg
    # quad (control_anchors 7: 0.15-0.45 /s per kg), 0.04 N/(m/s)^2 = 1/2 rho CdA with
    # CdA ~ 0.065 m^2. Then 0.2 N <-> 0.6 m/s and 5 N <-> 8.0 m/s of wind.
    linear_n_per_m_s: 0.3
    quadratic_n_per_m2_s2: 0.04

  turbulence:                       # Dryden gusts (sitl.plant.wind.DrydenTurbulence)
    # V in the Dryden filters is the airspeed, floored here: at hover the frozen-
    # turbulence assumption fails and V -> 0 would make the gusts static (~1 m/s).
    min_airspeed_m_s: 1.0           # m/s
    # MIL-F-8785C's low-altitude form holds from 10 ft; below it the scales of 10 ft are used.
    min_altitude_m: 3.048           # m (10 ft)

  noise:                            # EKF-like state estimate = truth + these (when on)
    # Measured on the real ArduCopter 4.7-dev SITL (EKF3, SITL's noise-free 5 Hz GPS with
    # 100 ms lag): LOCAL_POSITION_NED at 50 Hz against the simulator's true state
    # (dataflash SIM2), calm and 5 m/s, hover and the paper circle (sitl/plant/sensors.py).
    position_std_m: 0.001           # m, white (what is left after the wander: < 1 mm)
    position_wander_std_m: 0.006    # m, Gauss-Markov wander per axis (measured 4-9 mm)
    position_wander_time_s: 1.5     # s, its correlation time (autocorrelation 0.8 at 0.5 s, 0.55 at 1 s)
    position_bias_walk_m_per_sqrt_s: 0.001   # m/sqrt(s), slow drift (mean error moved <= 1.7 cm in 40 s)
    position_delay_s: 0.03          # s, position behind the truth (residual smallest at 30 ms)
    velocity_std_m_s: 0.002         # m/s, white (residual after the terms below: 1.5-3 mm/s)
    # Constant in every real flight, hover included, while the position does not drift:
    # with the companion's Kp = 3 /s it alone holds the track ~1 cm off (seen: 7.6 / -6.6 mm).
    velocity_bias_ned_m_s: [-0.019, 0.018, 0.0]   # m/s
    velocity_heading_error_deg: -0.75   # deg, velocity turned about the vertical (+-1.3 % cross term)
    velocity_delay_s: 0.01          # s, velocity behind the truth (residual smallest at 0-20 ms)
    attitude_std_rad: 0.001         # rad, white
    rate_std_rad_s: 0.005           # rad/s, white
    attitude_delay_s: 0.0           # s (ATTITUDE comes from the gyro-propagated state)
  seed: 1                           # default RNG seed for noise and turbulence


autopilot:                          # the fake ArduCopter (sitl.autopilot, stwind-sitl)
  # ArduCopter parameters it boots with are given in SI here; over MAVLink they appear
  # under their ArduCopter names and units (reference "arducopter_semantics.md").
  sysid: 1                          # MAV_SYSID (4.7's name of SYSID_THISMAV)
  component_id: 1                   # MAV_COMP_ID_AUTOPILOT1
  # Rate of the fake firmware's main loop (mode logic, position controller, telemetry
  # scheduling); must divide sim.physics_rate_hz. Reported as SCHED_LOOP_RATE, so
  # message intervals faster than 0.8 of it are DENIED as ArduCopter does.
  loop_rate_hz: 200.0               # Hz
  heartbeat_hz: 1.0                 # Hz (ArduCopter: 1 Hz)
  timesync_interval_s: 10.0         # s, unsolicited TIMESYNC (observed ~0.1 Hz)
  # Home / EKF origin: lat deg, lon deg, ground altitude m AMSL (ArduPilot SITL's CMAC).
  home: [-35.3632621, 149.1652374, 584.0]
  guid_options: 0                   # GUID_OPTIONS bitmask; 8 = SET_ATTITUDE_TARGET thrust as thrust
  guid_timeout_s: 3.0               # s, GUID_TIMEOUT (ArduCopter default 3, range 0.1-5)
  # The companion's Lua watchdog (stwind_companion/service/stwind_watchdog.lua) installed
  # with SCR_ENABLE 1: BRAKE when setpoints stop (docs/arducopter.md#companion-watchdog).
  companion_watchdog: false
  # ANGLE_MAX: ArduCopter's default 30 deg. LAND (the wind alarm's hand-over) holds
  # position only up to m g tan(ANGLE_MAX): 5.9 N at 30 deg for the 1.05 kg vehicle, and
  # the companion sets its alarm levels as fractions of that; the paper's scenarios fly
  # 45 deg (10.3 N, config/vehicles/paper-quad.yaml). Applied to the built-in position
  # controller only, never to SET_ATTITUDE_TARGET (the companion limits tilt).
  angle_max_deg: 30.0               # deg (parameter ANGLE_MAX 3000 cdeg)
  land_speed_m_s: 0.5               # m/s, LAND_SPEED 50 cm/s (final descent)
  land_speed_high_m_s: 0.0          # m/s, LAND_SPEED_HIGH; 0 = use WPNAV_SPEED_DN above LAND_ALT_LOW
  land_alt_low_m: 10.0              # m, LAND_ALT_LOW 1000 cm
  disarm_delay_s: 10.0              # s, DISARM_DELAY: auto-disarm when landed (not in LAND)
  wpnav_speed_m_s: 10.0             # m/s, WPNAV_SPEED 1000 cm/s
  wpnav_accel_m_s2: 2.5             # m/s^2, WPNAV_ACCEL 250 cm/s^2
  wpnav_speed_up_m_s: 2.5           # m/s, WPNAV_SPEED_UP 250 cm/s (also the climb-rate scale of thrust 1.0)
  wpnav_speed_dn_m_s: 1.5           # m/s, WPNAV_SPEED_DN 150 cm/s (climb-rate scale of thrust 0.0)
  wpnav_accel_z_m_s2: 1.0           # m/s^2, WPNAV_ACCEL_Z 100 cm/s^2 (take-off: 2 m in ~2.8 s)
  rtl_alt_m: 15.0                   # m, RTL_ALT 1500 cm above home
  # MOT_THST_HOVER as reported at boot: ArduCopter's compiled default 0.35
  # (AP_MotorsMulticopter.h; SITL's copter.parm sets 0.39 for its 3 kg frame). The
  # plant's true hover throttle is m g / T_max = 10.30 / 21.0 = 0.49: with learning on
  # (below) it converges in flight, as ArduCopter's does. A stale value that is never
  # learned (0.54, learning 0) is a scenario option (PAPER_VEHICLE_AUTOPILOT).
  mot_thst_hover: 0.35              # MOT_THST_HOVER (0..1 throttle)
  # MOT_THST_EXPO the firmware linearizes with; equal to sim.thrust_expo the produced
  # thrust is linear in the throttle; set it differently and the linearization is wrong.
  mot_thst_expo: 0.65               # MOT_THST_EXPO
  # MOT_HOVER_LEARN: ArduCopter's default 2 learns MOT_THST_HOVER in level, slow flight
  # (time constant 10 s; observed 0.39 -> 0.37 in a minute) and saves it on disarm
  # (a PARAM_VALUE on every link); 1 learns without saving, 0 keeps it stale.
  mot_hover_learn: 2
  arming_delay_s: 2.0               # s, ARMING_DELAY: motors stay at idle after arming
  spool_time_s: 0.5                 # s, MOT_SPOOL_TIME: ground idle -> full throttle range
  fs_ekf_thresh: 0.8                # FS_EKF_THRESH: EKF variance above it = unhealthy
  # Lock-step (--lockstep): after each position sample sent while a companion streams
  # setpoints, wait for its next setpoint at most this long (wall time), then go on.
  lockstep_timeout_s: 0.2           # s (wall)
  signing_key_hex: ""               # 64 hex chars = MAVLink 2 signing key; "" = signing off

  psc:                              # AC_PosControl of the fake firmware: ArduCopter's defaults in SI
    pos_xy_p: 1.0                   # 1/s        (PSC_POSXY_P 1.0)
    vel_xy_p: 2.0                   # 1/s        (PSC_VELXY_P 2.0)
    vel_xy_i: 1.0                   # 1/s^2      (PSC_VELXY_I 1.0)
    vel_xy_d: 0.25                  # -          (PSC_VELXY_D 0.25)
    vel_xy_imax_m_s2: 10.0          # m/s^2      (PSC_VELXY_IMAX 1000 cm/s^2)
    vel_xy_filter_hz: 5.0           # Hz         (PSC_VELXY_FLTE/FLTD 5 Hz)
    pos_z_p: 1.0                    # 1/s        (PSC_POSZ_P 1.0)
    vel_z_p: 5.0                    # 1/s        (PSC_VELZ_P 5.0)
    # ArduCopter's acceleration loop (PSC_ACCZ_P/I) is folded into the velocity loop: its
    # integrator absorbs a hover-thrust error (10 % settles in ~2 s, as PSC_ACCZ_I does).
    vel_z_i: 1.0                    # 1/s^2
    vel_z_imax_m_s2: 8.0            # m/s^2      (PSC_ACCZ_IMAX 800 per-mille, scaled)
    # Thrust range of the built-in controllers, fractions of the plant's max thrust:
    # idle-ish floor and 10 % headroom for the attitude loop (throttle 0.05 .. 0.9).
    thrust_min_fraction: 0.05
    thrust_max_fraction: 0.9

  boot:                             # s of sim time after boot (observed on ArduCopter 4.7-dev SITL)
    ready_s: 2.4                    # "ArduPilot Ready"; HEARTBEAT system_status BOOT before
    ekf_attitude_s: 4.4             # "EKF3 IMU0 initialised": attitude and vertical estimate
    gps_detected_s: 9.7             # "GPS 1: detected u-blox": GPS_RAW_INT gets a 3D fix
    ekf_origin_s: 19.9              # "EKF3 IMU0 origin set": home and GLOBAL_POSITION_INT valid
    arm_ready_s: 23.5               # arming checks pass in modes that need no position
    ekf_position_s: 41.5            # "EKF3 IMU0 is using GPS": flags 0x33f, LOCAL_POSITION_NED

  land_detector:                    # ArduCopter land_detector.cpp
    trigger_s: 1.0                  # s, LAND_DETECTOR_TRIGGER_SEC
    max_climb_rate_m_s: 1.0         # m/s, |vz| below this (land_detector: within 1 m/s of zero)
    max_accel_m_s2: 1.0             # m/s^2, LAND_DETECTOR_ACCEL_MAX on the filtered accel
    # ArduCopter needs the throttle at its lower limit; the built-in controller's
    # demanded thrust drops below this fraction of hover within ~0.3 s of touchdown.
    throttle_low_fraction_of_hover: 0.8
    # Observed: in a wind that needs more than ~15 deg of lean, the detector never fires
    # (the mixer keeps throttle up for roll/pitch authority); the vehicle sits armed.
    max_lean_deg: 15.0              # deg, commanded lean above this blocks detection
    # LAND disarms once landed and spooled down: observed ~2 s after touchdown.
    disarm_after_s: 1.0             # s after land_complete

  faults:                           # fault injection (tests); all off by default
    drop_in_fraction: 0.0           # fraction of received messages dropped
    drop_out_fraction: 0.0          # fraction of sent messages dropped
    corrupt_in_fraction: 0.0        # fraction of received datagrams/chunks with one byte flipped
    corrupt_out_fraction: 0.0       # fraction of sent messages with one byte flipped
    latency_s: 0.0                  # s of sim time added each way
    link_cut_start_s: 0.0           # s after boot: nothing in or out during the window
    link_cut_duration_s: 0.0        # s; 0 = no cut
    gps_glitch_start_s: 0.0         # s after boot
    gps_glitch_duration_s: 0.0      # s; 0 = no glitch
    gps_glitch_offset_m: [5.0, 0.0, 0.0]   # m NED jump of the reported position during a glitch
    ekf_unhealthy_start_s: 0.0      # s after boot
    ekf_unhealthy_duration_s: 0.0   # s; 0 = none (variances above FS_EKF_THRESH, failsafe after 1 s)
    seed: 7                         # RNG seed of the drop/corrupt draws
