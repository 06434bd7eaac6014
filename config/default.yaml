# stwind-companion default configuration.
#
# The companion's config, what ships to the drone. The single source of its defaults:
# every key must be here, a user file (--config FILE, /etc/stwind-companion/config.yaml
# on the drone) overrides any subset of them; for your vehicle the mass is enough
# (vehicle.mass_kg, README "Your vehicle"). The simulator's plant and fake autopilot
# have their own file, sitl/defaults.yaml (stwind-sitl --config, sim/demo --sitl-config).
# Units: SI and radians inside; config keys ending in _deg are degrees.
# Frames: NED world, FRD body (docs/method.md#frames-and-units).

vehicle:                            # what the owner knows of the vehicle (README "Your vehicle")
  # Take-off mass, weighed with battery and payload: the one figure to write.
  # The default is the paper's quadrotor (Table I, Hamadi et al., ICUAS 2019).
  mass_kg: 1.05                     # kg
  # Max thrust (N, all motors at full throttle: the motor/prop tables x motor count), if
  # known; otherwise thrust_to_weight is assumed. It only scales limits.thrust_max; the
  # thrust actually flown is mapped through the autopilot's MOT_THST_HOVER and learned
  # in flight (docs/method.md#thrust-mapping), and `check` compares it with 1 / MOT_THST_HOVER.
  max_thrust_n: null                # N, null = thrust_to_weight x weight
  thrust_to_weight: 2.03943         # 1.2 .. 6; the paper's quad: 21.0 N / 10.297 N

controller:
  # Gains that scale: the laws command accelerations and velocities (the mass enters only
  # where a force becomes an acceleration), so these gains carry across vehicles of any
  # mass. What they are tuned against is the inner loop: ArduCopter's default attitude
  # control (ATC_INPUT_TC 0.15 s, a 10 deg tilt step 90 % in ~0.3-0.37 s, the rate loops
  # tuned for the airframe). Much slower (a large or soft-tuned frame, 90 % in > 0.6 s,
  # or added link latency): lower horizontal.kp / k1 and the observer's L until the
  # steady circle error stops limit-cycling, and set attitude_time_constant_s to the
  # vehicle's ATC_INPUT_TC. Much faster (< 0.15 s): kp / k1 may rise a step. To see it,
  # fly the paper circle (`sim --vehicle FILE` with your plant, or `run` in calm air)
  # and watch the steady RMSE and the tilt-command chatter in cycles.csv; `stwind-companion
  # tune` searches the gains on your vehicle's simulated plant.
  name: sta-observer                # sta-observer | sta | adaptive-sta | pid | pid-observer
  rate_hz: 50.0                     # Hz, outer-loop rate (one cycle per telemetry sample)

  altitude:                         # docs/method.md#altitude-law, paper eqs. 19-29
    lambda_z: 2.5                   # 1/s, surface slope (paper Table II lambda_1z)
    k1: 4.5                         # m^0.5/s^2 ... acts on acceleration (paper K1z')
    k2: 4.5                         # m/s^3, integral gain (paper K2z')
    # sat(s/eps) in place of sgn in both STA terms: at 50 Hz the sgn form chatters the
    # thrust (on the real firmware the sgn integral swung throttle 0.29-0.40).
    # eps is sized to the noise on s = e_v + lambda e_p (~0.03-0.05 m/s with the sim's
    # default noise): paper-circle 5 N with noise, eps 0.05 -> 0.2 cuts the thrust
    # chatter from 1.2 to 0.3 N std and, since the thrust enters the observer's known
    # input, the force-estimate error from 0.19 to 0.08 N; noise off it costs nothing.
    sat_eps_m_s: 0.2                # m/s

  horizontal:                       # docs/method.md#horizontal-law, paper eqs. 38-50
    # Tuned, not the paper's (config/paper.yaml has Table II): the paper's Kp=1, K1=0.5,
    # K2=0.25 leave metres of lag on the 5 N ramp. Tuned on paper-circle 5 N in the
    # in-process sim (ArduCopter-like attitude loop, 90 % of a step in ~0.3 s), noise off
    # / on: Kp 2-4 x K1 1-3 all fly, with MSE 0.0006-0.002 m^2; Kp=4 with K1=3 starts
    # to limit-cycle through the attitude lag (steady 1.9 cm, 8.7 cm with noise). Kp=3,
    # K1=2 sits in the middle of the flat region (MSE 0.0008/0.0001, steady 0.3 cm; with
    # noise 0.0016/0.0012, steady 5.3 cm, most of it the simulated GPS wander), one step
    # of margin from the limit cycle in both gains.
    kp: 3.0                         # 1/s, position gain of v_ref = v_r - Kp (p - p_r)
    k1: 2.0                         # K1 of -K1 |sigma|^(2/3) sgn(sigma)
    k2: 0.25                        # K2 of -K2 INT |sigma|^(1/3) sgn(sigma)
    # sat(sigma/eps) in the law: removes the mm-cm limit cycle of the |sigma|^(2/3) term
    # against the attitude lag (paper eq. 54). 0.03 m/s is enough noise-free;
    # 0.1 m/s keeps the velocity/position noise (sigma noise ~0.04 m/s) inside the
    # boundary layer: steady RMSE noise-off 0.12 -> 0.32 cm, roll-command chatter with
    # noise 3.3 -> 1.8 deg std on paper-circle 5 N.
    sat_eps_m_s: 0.1                # m/s

  observer:                         # super-twisting wind-force observer, docs/method.md#observer
    # a_k = lambda_k L^(1/(3-k)), lambda = (3, 1.5, 1.1), L = 3 m/s^4 (bound on |b''|):
    # a0 = 3 L^(1/3), a1 = 1.5 L^(1/2), a2 = 1.1 L. The paper's Table III (a2 = 0.05,
    # L ~ 0.05) lags seconds behind a 5 N wind ramped in over 2 s (b' ~ 2.4 m/s^3).
    # Measured on paper-circle 5 N (noise off / on), force-estimate RMS error after 15 s,
    # and MSE y noise off: L 0.3 -> 0.000 / 0.04 N, MSE y 0.0059 (lags the ramp 1.2 s);
    # L 1 -> 0.001 / 0.06 N, 0.0009; L 3 -> 0.002 / 0.08 N, 0.00008; L 10 -> 0.006 /
    # 0.16 N, 0.00005; L 30 -> 0.019 / 0.65 N (chatters under noise). L = 3 follows the
    # ramp within 0.1 s and keeps the noise in the estimate low (1.6 % of 5 N); larger L
    # buys nothing but noise.
    gains_x: [4.327, 2.598, 3.3]
    gains_y: [4.327, 2.598, 3.3]
    deadband_n: 0.05                # N, |F_hat_i| below this is not fed to the law (paper V.B)

  adaptive_sta:                     # docs/method.md#baselines, Shtessel-Taleb-Plestan 2012, paper Table IV
    # Mapping of Table IV: lambda1 -> lambda (surface slope s = e' + lambda e);
    # lambda2 -> alpha_initial (the starting STA gain); lambda3 has no counterpart in the
    # 2012 law and is unused; omega -> omega (adaptation rate); eta -> eta (floor-recovery
    # rate); beta -> epsilon (beta_i = 2 epsilon alpha_i, the integral gain's scale).
    # mu (not in the table) must exceed the sampled STA's accuracy at 50 Hz or alpha winds
    # up without end (control_anchors 1a); alpha is clamped to [alpha_min, alpha_max].
    # alpha_max (not in the table) is what keeps this baseline flying: on this plant the
    # STA's sqrt term limit-cycles against the attitude lag for alpha >~ 2.5 (lambda 2.5),
    # the adaptation reads that limit cycle as |sigma| > mu and winds alpha up until the
    # vehicle is lost (seen with alpha_max 5-20 on paper-circle). sat(sigma/eps) in place
    # of sgn, as the paper does for its own laws (eq. 54).
    x: {lambda: 2.5, omega: 4.1, eta: 1.03, epsilon: 0.5, mu: 0.05, alpha_min: 0.1, alpha_max: 2.0, alpha_initial: 1.25, sat_eps_m_s: 0.05}
    y: {lambda: 2.5, omega: 4.1, eta: 1.03, epsilon: 0.5, mu: 0.05, alpha_min: 0.1, alpha_max: 2.0, alpha_initial: 1.25, sat_eps_m_s: 0.05}
    z: {lambda: 5.0, omega: 6.8, eta: 3.25, epsilon: 0.8, mu: 0.05, alpha_min: 0.1, alpha_max: 6.0, alpha_initial: 3.12, sat_eps_m_s: 0.05}

  pid:                              # ArduCopter AC_PosControl defaults, in SI (docs/method.md#baselines)
    pos_xy_p: 1.0                   # 1/s        (PSC_POSXY_P 1.0)
    vel_xy_p: 2.0                   # 1/s        (PSC_VELXY_P 2.0)
    vel_xy_i: 1.0                   # 1/s^2      (PSC_VELXY_I 1.0)
    vel_xy_d: 0.25                  # -          (PSC_VELXY_D 0.25)
    vel_xy_imax_m_s2: 10.0          # m/s^2      (PSC_VELXY_IMAX 1000 cm/s^2)
    vel_xy_filter_hz: 5.0           # Hz         (PSC_VELXY_FLTE/FLTD 5 Hz)
    pos_z_p: 1.0                    # 1/s        (PSC_POSZ_P 1.0)
    vel_z_p: 5.0                    # 1/s        (PSC_VELZ_P 5.0)
    # ArduCopter closes a third, acceleration loop (PSC_ACCZ_P/I) on the IMU; its
    # integrator is what absorbs a hover-thrust error. The state estimate carries no
    # acceleration, so here that integrator acts on the velocity error; 1.0 /s^2 settles
    # a 10 % hover-thrust error in ~2 s, as PSC_ACCZ_I does on a real vehicle.
    vel_z_i: 1.0                    # 1/s^2
    vel_z_imax_m_s2: 8.0            # m/s^2      (PSC_ACCZ_IMAX 800 per-mille, scaled)

  # Telemetry-to-actuation delay the laws compensate (docs/method.md#latency): measured
  # (the loop latency link.* measures by TIMESYNC) or off. The laws then act on the state
  # predicted that far ahead through the commands already sent, the tilt following them
  # with attitude_time_constant_s (ATC_INPUT_TC 0.15 s), and on the reference as far
  # ahead. On the real firmware (3 kg frame, paper circle, 5 m/s, speed-up 1) with round
  # trip added by a relay, steady RMSE measured / off: 0 ms 1.46 cm; 50 ms 1.69 / 3.7 cm;
  # 100 ms 1.90 cm / a limit cycle (thrust 3-54 N, tilt at 40 deg, 57 cm); 200 ms 2.17 /
  # 80 cm. The fake autopilot (same frame): 50 ms 1.82, 100 ms 1.82, 200 ms 2.55 cm.
  latency_compensation: "measured"  # measured | off
  attitude_time_constant_s: 0.15    # s

  engagement:                       # bumpless engagement (trajectory.Join)
    # The reference starts at the vehicle's position, velocity and acceleration and
    # joins the mission as a critically damped third-order offset, its acceleration and
    # jerk inside these limits (ArduCopter shapes its own targets the same way:
    # AC_PosControl with PSC_JERK_NE 5 m/s^3). 0.8 m/s^2 of extra acceleration is under
    # 5 deg of extra tilt; the paper circle's 0.94 m/s start is joined in ~4 s.
    accel_max_m_s2: 0.8               # m/s^2
    jerk_max_m_s3: 5.0                # m/s^3 (PSC_JERK_NE)

limits:
  # Hard bounds on every command. 40 deg (ArduCopter's default ANGLE_MAX is 30 deg): with
  # thrust-to-weight ~2 this gives a wind capacity m g tan(40 deg) = 8.6 N on the
  # paper's quad, so its 5 N case is flyable with margin (docs/method.md#wind-alarm).
  angle_max_deg: 40.0               # deg, tilt of the commanded thrust vector
  # Thrust range relative to the vehicle: the floor keeps the rotors spinning and the
  # attitude controllable, the ceiling leaves headroom for the attitude loop.
  thrust_min_fraction_of_weight: 0.097116  # of the weight (1.0 N on the paper's quad)
  thrust_max_fraction_of_max_thrust: 0.9   # of vehicle.max_thrust_n (18.9 N on the paper's quad)
  thrust_min_n: null                # N, explicit override of the fraction (null: from it)
  thrust_max_n: null                # N, explicit override of the fraction (null: from it)
  # Command shaping, applied after the law as a last guard: no cycle asks for more than
  # the inner loop can follow. ArduCopter's attitude shaping reaches ATC_ACCEL_R/P_MAX
  # (1100 deg/s^2) x ATC_INPUT_TC (0.15 s) = 165 deg/s; a 40 deg step then takes 0.24 s.
  tilt_rate_max_deg_s: 165.0        # deg/s, of the commanded thrust axis
  # The whole thrust range (thrust_min_n .. thrust_max_n) in this time at the fastest:
  # ArduCopter's MOT_SPOOL_TIME (0.5 s) spools the motors over the full range as fast.
  thrust_range_time_s: 0.5          # s

thrust_scale:                       # online thrust-scale estimate, docs/method.md#thrust-mapping
  # The hover throttle an autopilot reports (MOT_THST_HOVER) can be 10-25 % off; the
  # estimator learns the ratio true/assumed thrust from the vertical dynamics,
  # m a_z = m g - k T cos(tilt), low-pass filtered with this time constant.
  time_constant_s: 2.0              # s
  max_correction: 0.4               # fraction: k stays within [1 - 0.4, 1 + 0.4]
  max_accel_m_s2: 3.0               # m/s^2: learn only while |a_z| is below this

alarm:                              # on |F_hat_xy|, docs/method.md#wind-alarm
  # Fractions of LAND's capacity m g tan(ANGLE_MAX), with the ANGLE_MAX the autopilot
  # reports on connect: after the alarm the autopilot's LAND must hold the vehicle, so
  # the alarm stays below 75 % of what it holds (`check` FAILs above). On the paper's
  # quad with ANGLE_MAX 45 deg (10.30 N) they are 5.5 N and 6.5 N: the paper's 5 N is
  # flown, and in wind-ramp (0 -> 8 N over 40 s) it alarms ~1 s after 6.5 N.
  # With ArduCopter's default 30 deg a 3 kg vehicle warns at 9.1 N and lands at 10.7 N.
  warn_fraction: 0.534137           # of m g tan(ANGLE_MAX): 5.5 N / 10.297 N
  warn_hold_s: 1.0                  # s above the level before the warning
  alarm_fraction: 0.631253          # of m g tan(ANGLE_MAX): 6.5 N / 10.297 N
  alarm_hold_s: 1.0                 # s above the level before the alarm (LAND)
  # Fixed levels in N instead (both or neither), e.g. to match another vehicle's logs.
  warn_force_n: null                # N
  alarm_force_n: null               # N

mavlink:                            # the companion's MAVLink link (docs/arducopter.md#telemetry-and-streams, docs/arducopter.md#signing)
  # pymavlink URL: udpin:0.0.0.0:14550 (ArduCopter's -A udp:127.0.0.1:14550 output),
  # udpout:HOST:PORT, tcp:HOST:PORT, serial:/dev/ttyAMA0:921600 or /dev/serial0,921600.
  connect: "udpin:0.0.0.0:14550"
  baud: 921600                      # baud for a serial URL that gives none
  # The companion shares the vehicle's sysid with MAV_COMP_ID_ONBOARD_COMPUTER (191)
  # (docs/arducopter.md#the-companions-identity); never 255, whose heartbeat would drive ArduCopter's GCS failsafe.
  source_system: 1
  source_component: 191
  target_system: 1                  # the autopilot's sysid (SYSID_THISMAV / MAV_SYSID)
  target_component: 1               # MAV_COMP_ID_AUTOPILOT1
  heartbeat_rate_hz: 1.0            # Hz, own HEARTBEAT (type 18, autopilot 8; mavlink.io: ~1 Hz)
  # MAVLink 2 signing key: a file holding the 32-byte secret, raw or as 64 hex digits,
  # the same key as SETUP_SIGNING gave the autopilot. "" = unsigned link.
  signing_key_file: ""
  # GUID_OPTIONS bit 3 (8) makes SET_ATTITUDE_TARGET.thrust a thrust; without it the
  # field is a climb rate (docs/method.md#thrust-mapping). false: refuse to fly and say how to fix it;
  # true: set the bit on connect (PARAM_SET, confirmed by PARAM_VALUE).
  set_guid_options: false
  # Timeouts are vehicle seconds: at a simulator speed-up of N they last 1/N of the
  # wall time (run --time-scale, demo --speedup).
  command_timeout_s: 1.0            # s, wait for COMMAND_ACK before re-sending
  command_retries: 3                # re-sends after the first try, then a clear failure
  mode_confirm_timeout_s: 3.0       # s, HEARTBEAT.custom_mode must show a new mode (1 Hz: 3 beats)
  param_timeout_s: 1.0              # s, wait for PARAM_VALUE (no reply at all for unknown names)
  publish_rate_hz: 4.0              # Hz, NAMED_VALUE_FLOAT WIND_FX / WIND_FY / WIND_ALRM
  streams:                          # MAV_CMD_SET_MESSAGE_INTERVAL on connect (fallback REQUEST_DATA_STREAM)
    attitude_hz: 50.0               # ATTITUDE: the controller's attitude input
    local_position_ned_hz: 50.0     # LOCAL_POSITION_NED: one control cycle per sample
    ekf_status_report_hz: 2.0       # EKF health for WAITING_HEALTHY
    attitude_target_hz: 10.0        # echo of the flown target (thrust while the autopilot flies)
    sys_status_hz: 1.0              # battery and sensor health, logged
    global_position_int_hz: 5.0     # altitude above home, logged (ground-station view)
    # NAMED_VALUE_FLOAT: the fake autopilot's TRUE wind force (SIM_WF_N / SIM_WF_E), for
    # scoring the estimate in simulation; 0 on a real vehicle, which has no such truth.
    sim_truth_hz: 0.0

link:                               # telemetry loss
  # No valid LOCAL_POSITION_NED for timeout_s -> stop commanding (ArduCopter flies the
  # last target for GUID_TIMEOUT, then levels the vehicle and holds altitude; the deploy
  # guide sets GUID_TIMEOUT 0.5 s). Back within resume_s and still GUIDED -> re-engage
  # bumplessly from the vehicle as it is (held or levelled) and go on; longer -> request
  # LAND (nothing is sent while the link is down: a pilot may have taken over).
  timeout_s: 0.5                    # s
  resume_s: 2.0                     # s
  land_retry_s: 1.0                 # s, period of re-requests while LAND is not confirmed
  # Loop latency (telemetry stamp -> the autopilot has our message, vehicle time, by
  # TIMESYNC every latency_probe_period_s; docs/method.md#latency). Above latency_max_s
  # (median of the last answers) `check` FAILs, `run` refuses to engage, and in flight it
  # lands. The real firmware's own loop measures 2-6 ms. Compensated
  # (controller.latency_compensation) the 3 kg frame flies 200 ms added at 1.4x its
  # direct-link error, but the paper's faster-closing vehicle reaches 11x at 100 ms and
  # limit-cycles at 200 ms: the limit keeps every vehicle short of that.
  latency_max_s: 0.15               # s
  latency_probe_period_s: 1.0       # s

supervisor:                         # state machine
  # auto: the companion sets GUIDED, arms and takes off (the SITL demo); on_guided (the
  # drone default): the pilot arms and flies, the companion takes over when the pilot
  # selects GUIDED in the air and flies the mission from where the vehicle is.
  engage: on_guided
  # EKF_STATUS_REPORT flags that must all be set: ATTITUDE|VEL_HORIZ|VEL_VERT|
  # POS_HORIZ_REL|POS_HORIZ_ABS|POS_VERT_ABS|PRED_POS_HORIZ_REL|PRED_POS_HORIZ_ABS = 831,
  # as ArduPilot's autotest wait_ekf_happy; CONST_POS_MODE (128) and UNINITIALIZED
  # (1024) must be clear (docs/arducopter.md#telemetry-and-streams).
  ekf_required_flags: 831
  healthy_timeout_s: 120.0          # s, give up waiting for a healthy vehicle (real EKF: ~40 s)
  arm_retry_s: 2.0                  # s, re-try arming while pre-arm checks refuse
  takeoff_timeout_s: 30.0           # s, NAV_TAKEOFF must reach the altitude within this, else LAND
  takeoff_reached_fraction: 0.95    # take-off done at this fraction of mission.altitude_m
  airborne_altitude_m: 0.5          # m above ground: on_guided engages only above this
  # Touchdown from telemetry (in strong wind the autopilot's land detector may never
  # fire, docs/arducopter.md#land-and-the-land-detector): below touchdown_altitude_m above the take-off ground, |vz| under
  # touchdown_speed_m_s, for touchdown_hold_s.
  touchdown_altitude_m: 0.2         # m
  touchdown_speed_m_s: 0.1          # m/s
  touchdown_hold_s: 1.0             # s
  # ArduCopter disarms ~2 s after touchdown (reference, observed). Still armed this long
  # after touchdown -> "landed, still armed" is reported loudly.
  disarm_wait_s: 5.0                # s
  disarm_on_touchdown: false        # true: the companion then sends a (forced) disarm itself
  checks:                           # telemetry sanity checks: a failing sample is not flown
    max_attitude_age_s: 0.1         # s, newest ATTITUDE older than this vs the position sample
    # Position further than this from the prediction p + v dt is a glitch. At 50 Hz a
    # vehicle at 20 m/s moves 0.4 m per sample; an EKF reset or GPS glitch jumps metres.
    max_position_jump_m: 2.0        # m
    max_velocity_m_s: 30.0          # m/s, larger |v| is rejected as absurd
    # That many consecutive, mutually consistent jumped samples are an EKF position
    # reset: accepted, and the mission reference is shifted by the same offset.
    position_reset_samples: 10

mission:                            # what the companion flies once engaged (trajectory.py)
  # hover | line | circle | figure8, or the path of a mission YAML file (any of these,
  # or "type: waypoints" with a list "points_ned"). Positions are relative to where the
  # mission starts: where the take-off ended, at altitude_m (auto), or the vehicle (on_guided).
  name: circle
  altitude_m: 2.0                   # m above the take-off point (auto engage)
  hover:
    duration_s: 30.0                # s
  circle:                           # paper-circle of docs/method.md#scenarios-and-metrics: R 3 m, period 20 s, 40 s
    radius_m: 3.0
    period_s: 20.0
    duration_s: 40.0
    direction: 1.0                  # +1 east side (paper), -1 mirrored
  figure8:
    size_m: 3.0                     # m, half-width along north
    period_s: 20.0
    duration_s: 40.0
  line:                             # paper-line of docs/method.md#scenarios-and-metrics: 12 m east at 0.3 m/s, then hold
    offset_ned_m: [0.0, 12.0, 0.0]
    speed_m_s: 0.3
    hold_s: 5.0

logging:                            # flight logs
  log_dir: flight-logs              # one sub-folder per flight (systemd: LogsDirectory)
  tlog: true                        # raw MAVLink both ways (.tlog: pymavlink, MAVExplorer)
  csv: true                         # per-cycle table: state, reference, command, wind, alarm
  status_period_s: 1.0              # s of wall time between live status lines

service:                            # on the drone under systemd (systemd/stwind-companion.service)
  # SIGTERM (systemctl stop, shutdown) while the companion flies the vehicle: request
  # this mode, confirm it from HEARTBEAT, then exit. LAND (default) | BRAKE | LOITER;
  # a landing already under way stays LAND. The pilot's own modes are never changed.
  exit_mode: LAND
  # Started with the vehicle armed and flying in GUIDED (the service restarted
  # mid-flight, e.g. after a watchdog kill): request this mode and never silently
  # re-engage. LAND (default) | BRAKE | LOITER. With supervisor.engage on_guided the
  # companion then waits for the pilot to select GUIDED again; with auto it exits.
  on_restart_in_flight: LAND
  # s (vehicle time): the exit mode must show in HEARTBEAT.custom_mode within this,
  # else the exit is reported as failed (status 1). Below the unit's TimeoutStopSec (30 s).
  exit_confirm_timeout_s: 10.0
  # stwind-companion check (preflight, never arms):
  check_heartbeat_timeout_s: 10.0   # s, wait for the autopilot's first HEARTBEAT
  check_rate_window_s: 3.0          # s of vehicle time (time_boot_ms) the message rates are measured over
  check_min_rate_fraction: 0.8      # a stream passes at >= this fraction of its configured rate (less one message: the window's phase)

replay:                             # stwind-companion replay LOG: wind forces from flight logs
  rate_hz: 50.0                     # Hz, fixed step the log is resampled onto (= controller.rate_hz: the observer's live step)
  max_gap_s: 0.5                    # s, a longer hole in velocity, attitude or thrust restarts the observer
  # s after a take-off or an observer restart before the estimate is scored against a
  # logged true force (the fake autopilot's NAMED_VALUE_FLOAT SIM_WF_N / SIM_WF_E)
  settle_s: 3.0
  # On the ground although the autopilot says flying (its land detector may not fire in
  # wind, docs/arducopter.md#land-and-the-land-detector):
  # vertical thrust below this fraction of the weight with |vd| below
  # ground_max_climb_m_s for ground_hold_s. Airborne such a thrust deficit drops the
  # vehicle at >= 0.4 g: |vd| would pass 2 m/s within the hold time.
  ground_thrust_fraction: 0.6
  ground_max_climb_m_s: 0.3         # m/s
  ground_hold_s: 0.5                # s
  # Learn the ratio true/logged thrust from the vertical dynamics in flight (docs/method.md#thrust-mapping,
  # thrust_scale section): logs report a stale hover throttle (0.39 in the shared SITL
  # logs for a true ~0.367), which would scale F_hat by the same error.
  learn_thrust_scale: true
  hover_throttle: 0.0               # 0-1, overrides the log's CTUN.ThH / MOT_THST_HOVER; 0 = the log's own
  # How alarm.* (the levels vehicle.mass_kg gets from the log's ATC_ANGLE_MAX / ANGLE_MAX)
  # apply to the logged vehicle: none = the same newtons; mass = the same m/s^2;
  # capacity = the same fractions of m g tan(angle_max) of the logged vehicle (fixed
  # alarm.*_force_n: as fractions at limits.angle_max_deg; docs/method.md#wind-alarm).
  threshold_scaling: capacity
  tlog_thrust_source: auto          # auto (first present) | attitude_target | servo_output_raw | vfr_hud
  param_defaults:                   # used, with a warning, when a log lacks the parameter
    # MOT_THST_HOVER only as the starting point of the learned thrust scale (without
    # learn_thrust_scale a log lacking it is an error): k corrects it within +-40 %.
    mot_thst_hover: 0.35            # MOT_THST_HOVER, ArduCopter default
    mot_thst_expo: 0.65             # MOT_THST_EXPO, ArduCopter default
    mot_spin_min: 0.15              # MOT_SPIN_MIN
    mot_spin_max: 0.95              # MOT_SPIN_MAX
    mot_pwm_min: 1000.0             # us, MOT_PWM_MIN (0 in a log means RC3_MIN: 1000 on SITL)
    mot_pwm_max: 2000.0             # us, MOT_PWM_MAX
    motor_count: 4                  # motors on servo1..N when the log has no SERVOn_FUNCTION
    angle_max_deg: 30.0             # deg, ATC_ANGLE_MAX (ANGLE_MAX 3000 cdeg before Copter 4.7)
