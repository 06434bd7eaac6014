# The paper's quadrotor (Hamadi et al., ICUAS 2019, Table I) as the simulator flies it:
# the default plant of `stwind-companion sim` and `demo`.
#
#     stwind-companion sim --scenario paper-circle --wind 5              (this preset by default)
#     stwind-sitl --config config/vehicles/paper-quad.yaml --connect ...
#
# A simulator config (sitl.config): layered on sitl/defaults.yaml, whose vehicle and
# sim.attitude sections already are this airframe's (a test keeps the two equal).
# The companion's profile of this vehicle is config/default.yaml's: vehicle.mass_kg 1.05
# (thrust-to-weight 2.04 as below).
#
# Sources: Table I (mass, arm, inertia, Kf, Kt); w_max is not in the paper, chosen for a
# thrust-to-weight of ~2 (docs/method.md#plant); motor lag 30 ms (typical 20-50 ms).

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

autopilot:
  # ANGLE_MAX 45 deg, as the paper's scenarios are flown: LAND then holds
  # m g tan(45 deg) = 10.3 N, above the 8 N the wind ramps to (ArduCopter's default
  # 30 deg holds 5.9 N, below the paper's own 5 N case plus margin).
  angle_max_deg: 45.0               # ANGLE_MAX 4500 cdeg
